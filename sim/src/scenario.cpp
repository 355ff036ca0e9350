// SPDX-License-Identifier: Apache-2.0
// Scenario maths of plumbsim: true tower tilt, mounting and device axes (scenario.hpp).
#include "plumb/sim/scenario.hpp"

#include <cmath>
#include <numbers>

#include "plumb/enum_names.hpp"

namespace plumb::sim {
namespace {
constexpr double kRadPerDeg = std::numbers::pi / 180.0;
constexpr double kDayS = 86400.0;

double pick(const std::string& axis, double x, double y) {
  const double v = (axis.size() == 2 && axis[1] == 'Y') ? y : x;
  return (!axis.empty() && axis[0] == '-') ? -v : v;
}
}  // namespace

constexpr EnumName<FaultKind> kFaultKindNames[] = {
    {FaultKind::none, "none"},
    {FaultKind::no_reply, "no_reply"},
    {FaultKind::late_reply, "late_reply"},
    {FaultKind::crc_error, "crc_error"},
    {FaultKind::truncated, "truncated"},
    {FaultKind::garbage, "garbage"},
    {FaultKind::wrong_address, "wrong_address"},
    {FaultKind::stuck_value, "stuck_value"},
    {FaultKind::disconnect, "disconnect"},
};

const char* to_string(FaultKind k) noexcept { return name_of(kFaultKindNames, k, "?"); }

const std::vector<FaultKind>& all_fault_kinds() {
  static const std::vector<FaultKind> kAll{
      FaultKind::no_reply, FaultKind::late_reply,    FaultKind::crc_error,   FaultKind::truncated,
      FaultKind::garbage,  FaultKind::wrong_address, FaultKind::stuck_value, FaultKind::disconnect};
  return kAll;
}

std::optional<FaultKind> parse_fault_kind(const std::string& text) {
  for (auto k : all_fault_kinds())
    if (text == to_string(k)) return k;
  return std::nullopt;
}

LeanPoint lean_at(const std::vector<LeanPoint>& lean, double t_s) noexcept {
  if (lean.empty()) return {t_s, 0.0, 0.0};
  if (t_s <= lean.front().t_s) return {t_s, lean.front().x_deg, lean.front().y_deg};
  for (std::size_t i = 1; i < lean.size(); ++i) {
    const auto& a = lean[i - 1];
    const auto& b = lean[i];
    if (t_s <= b.t_s) {
      const double f = b.t_s > a.t_s ? (t_s - a.t_s) / (b.t_s - a.t_s) : 1.0;
      return {t_s, a.x_deg + f * (b.x_deg - a.x_deg), a.y_deg + f * (b.y_deg - a.y_deg)};
    }
  }
  return {t_s, lean.back().x_deg, lean.back().y_deg};
}

Truth truth_at(const SensorSpec& s, std::int64_t utc_ns, double t_s,
               const PlatformOverride* platform) {
  const auto& tilt = s.tilt;
  const double utc_s = static_cast<double>(utc_ns) * 1e-9;
  const double tod_s = std::fmod(utc_s, kDayS);
  const double daily =
      std::cos(2 * std::numbers::pi * (tod_s - tilt.thermal_peak_hour_utc * 3600.0) / kDayS);
  const double sway = std::sin(2 * std::numbers::pi * t_s / tilt.sway_period_s);
  const double h = t_s / 3600.0;
  Truth t;
  t.xt_deg = tilt.x_deg + tilt.drift_x_deg_per_h * h +
             tilt.sway_amplitude_deg * sway * std::cos(tilt.sway_direction_deg * kRadPerDeg) +
             tilt.thermal_amplitude_deg * daily * std::cos(tilt.thermal_direction_deg * kRadPerDeg);
  t.yt_deg = tilt.y_deg + tilt.drift_y_deg_per_h * h +
             tilt.sway_amplitude_deg * sway * std::sin(tilt.sway_direction_deg * kRadPerDeg) +
             tilt.thermal_amplitude_deg * daily * std::sin(tilt.thermal_direction_deg * kRadPerDeg);
  const LeanPoint lean = lean_at(tilt.lean, t_s);
  t.xt_deg += lean.x_deg;
  t.yt_deg += lean.y_deg;
  t.temperature_c = s.temperature.mean_c + s.temperature.amplitude_c * daily;
  if (platform) {
    t.xt_deg = platform->x_deg;
    t.yt_deg = platform->y_deg;
    if (platform->temperature_c) t.temperature_c = *platform->temperature_c;
  }
  // v_T = R2(psi) v_S (conventions §5), so v_S = R2(-psi) v_T.
  const double psi = s.mount.yaw_deg * kRadPerDeg;
  const double vx = std::sin(t.xt_deg * kRadPerDeg);
  const double vy = std::sin(t.yt_deg * kRadPerDeg);
  const double sx =
      std::cos(psi) * vx + std::sin(psi) * vy + std::sin(s.mount.offset_x_deg * kRadPerDeg);
  const double sy =
      -std::sin(psi) * vx + std::cos(psi) * vy + std::sin(s.mount.offset_y_deg * kRadPerDeg);
  const double dt_c = t.temperature_c - s.mount.temp_ref_c;
  t.sx_deg = std::asin(std::fmax(-1.0, std::fmin(1.0, sx))) / kRadPerDeg +
             s.mount.temp_coeff_x_deg_per_c * dt_c;
  t.sy_deg = std::asin(std::fmax(-1.0, std::fmin(1.0, sy))) / kRadPerDeg +
             s.mount.temp_coeff_y_deg_per_c * dt_c;
  t.device_x_deg = pick(s.device_x, t.sx_deg, t.sy_deg);
  t.device_y_deg = pick(s.device_y, t.sx_deg, t.sy_deg);
  return t;
}

}  // namespace plumb::sim
