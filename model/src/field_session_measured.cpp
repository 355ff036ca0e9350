// SPDX-License-Identifier: Apache-2.0
// The measured side of a field-session position (docs/calibration.md "Window", "Gates"):
// the inclinometer readings in the window at its mark, as pitch/roll (conventions.md §4),
// with the movement and quality gates.
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <set>

#include "field_session_internal.hpp"
#include "plumb/model/attitude.hpp"
#include "plumb/model/precision.hpp"
#include "plumb/model/rigid_fit.hpp"
#include "plumb/reading.hpp"
#include "plumb/units.hpp"

namespace plumb::model::fs {
namespace {

// Measured pitch/roll (beta_m, gamma_m) of one mapped reading (docs/conventions.md §4):
// asin type: sin X = -sin beta, sin Y = cos beta sin gamma;
// atan type: tan X = -tan beta / cos gamma, tan Y = tan gamma.
bool measured_pitch_roll(double x_deg, double y_deg, SensorType type, double* pitch_deg,
                         double* roll_deg) {
  if (!std::isfinite(x_deg) || !std::isfinite(y_deg) || std::fabs(x_deg) >= 90.0 ||
      std::fabs(y_deg) >= 90.0)
    return false;
  const double x = units::deg_to_rad(x_deg), y = units::deg_to_rad(y_deg);
  double beta = 0, gamma = 0;
  if (type == SensorType::asin_type) {
    beta = -x;
    const double s = std::sin(y) / std::cos(beta);
    if (!(std::fabs(s) < 1.0)) return false;
    gamma = std::asin(s);
  } else {
    gamma = y;
    beta = -std::atan(std::tan(x) * std::cos(gamma));
  }
  *pitch_deg = units::rad_to_deg(beta);
  *roll_deg = units::rad_to_deg(gamma);
  return true;
}

}  // namespace

void compute_measured(std::span<const SessionReading> readings, const FieldSessionOptions& opt,
                      PositionRow* row) {
  const auto w_ns = static_cast<std::int64_t>(std::llround(opt.window_s * kNsPerS));
  const std::int64_t t = row->mark_utc_ns;
  switch (opt.placement) {
    case WindowPlacement::before:
      row->window_start_utc_ns = t - w_ns;
      row->window_end_utc_ns = t;
      break;
    case WindowPlacement::centered:
      row->window_start_utc_ns = t - w_ns / 2;
      row->window_end_utc_ns = t + (w_ns - w_ns / 2);
      break;
    case WindowPlacement::after:
      row->window_start_utc_ns = t;
      row->window_end_utc_ns = t + w_ns;
      break;
  }
  std::vector<double> p, r;
  std::vector<std::optional<double>> temp;
  for (const auto& rd : readings) {
    if (rd.utc_ns < row->window_start_utc_ns || rd.utc_ns > row->window_end_utc_ns) continue;
    ++row->n_window;
    double pi = 0, ri = 0;
    if ((rd.quality & kQualityBadMask) != 0 ||
        !measured_pitch_roll(rd.x_deg, rd.y_deg, opt.sensor_type, &pi, &ri)) {
      ++row->n_bad_quality;
      continue;
    }
    p.push_back(pi);
    r.push_back(ri);
    temp.push_back(rd.temperature_c);
  }
  // Movement rule (docs/calibration.md): farther than movement_k * noise from the median.
  const double mp = median(p), mr = median(r);
  const double lim = opt.movement_k * opt.sensor_noise_deg;
  double sp = 0, sr = 0, st = 0;
  std::size_t nt = 0;
  std::vector<double> up, ur;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (std::fabs(p[i] - mp) > lim || std::fabs(r[i] - mr) > lim) {
      ++row->n_moving;
      continue;
    }
    up.push_back(p[i]);
    ur.push_back(r[i]);
    sp += p[i];
    sr += r[i];
    if (temp[i]) {
      st += *temp[i];
      ++nt;
    }
  }
  row->n_used = up.size();
  if (row->n_used == 0) {
    add_flag(row, PositionFlag::no_readings,
             "no usable inclinometer reading in the settled window (" +
                 std::to_string(row->n_window) + " in the window, " +
                 std::to_string(row->n_bad_quality) + " bad, " + std::to_string(row->n_moving) +
                 " moving)");
    return;
  }
  const double n = static_cast<double>(row->n_used);
  row->measured_pitch_deg = sp / n;
  row->measured_roll_deg = sr / n;
  double vp = 0, vr = 0;
  for (std::size_t i = 0; i < up.size(); ++i) {
    vp += (up[i] - row->measured_pitch_deg) * (up[i] - row->measured_pitch_deg);
    vr += (ur[i] - row->measured_roll_deg) * (ur[i] - row->measured_roll_deg);
  }
  row->measured_pitch_std_deg = row->n_used > 1 ? std::sqrt(vp / (n - 1)) : 0.0;
  row->measured_roll_std_deg = row->n_used > 1 ? std::sqrt(vr / (n - 1)) : 0.0;
  if (nt > 0) row->temperature_c = st / static_cast<double>(nt);
  const double worst = std::max(row->measured_pitch_std_deg, row->measured_roll_std_deg);
  if (worst > opt.sensor_noise_deg)
    add_flag(row, PositionFlag::platform_moved,
             "inclinometer std " + fmt_fixed(row->measured_pitch_std_deg, 4) + " / " +
                 fmt_fixed(row->measured_roll_std_deg, 4) +
                 " deg (pitch / roll) above the sensor noise class " +
                 fmt_fixed(opt.sensor_noise_deg, 4) + " deg: the platform moved");
  if (2 * (row->n_bad_quality + row->n_moving) > row->n_window)
    add_flag(row, PositionFlag::readings_excluded,
             std::to_string(row->n_bad_quality + row->n_moving) + " of " +
                 std::to_string(row->n_window) +
                 " readings in the window excluded (bad quality or moving)");
}

}  // namespace plumb::model::fs
