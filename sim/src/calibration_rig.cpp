// SPDX-License-Identifier: Apache-2.0
// The calibration rig's forward model and timeline (calibration_rig.hpp; sim/README.md
// "Calibration rig").
#include "plumb/sim/calibration_rig.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <limits>
#include <numbers>
#include <set>

namespace plumb::sim {
namespace {

constexpr double kRadPerDeg = std::numbers::pi / 180.0;
constexpr double kDegPerArcsec = 1.0 / 3600.0;

using Mat = std::array<Neu, 3>;

Mat mul(const Mat& a, const Mat& b) {
  Mat r{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) r[i][j] += a[i][k] * b[k][j];
  return r;
}

Neu mat_vec(const Mat& m, const Neu& v) {
  Neu r{};
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k) r[i] += m[i][k] * v[k];
  return r;
}

double wrap360(double deg) {
  double w = std::fmod(deg, 360.0);
  if (w < 0) w += 360.0;
  if (w >= 360.0) w -= 360.0;
  return w;
}

// Smooth 0..1 ramp of a move (zero slope at both ends).
double ramp(double u) { return 0.5 - 0.5 * std::cos(std::numbers::pi * std::clamp(u, 0.0, 1.0)); }

}  // namespace

Mat rig_rotation(double alpha_deg, double beta_deg, double gamma_deg) {
  // Paper eq. 1: the elementary rotations about U (alpha), E (beta) and N (gamma), on
  // (N, E, U) triples (docs/geodesy.md "Convention"). Ry's third row (-sin b, 0, cos b) makes
  // the N axis' U component -sin(beta): beta > 0 lowers +N_PT (conventions §3).
  const double a = alpha_deg * kRadPerDeg, b = beta_deg * kRadPerDeg, g = gamma_deg * kRadPerDeg;
  const Mat rz{Neu{std::cos(a), -std::sin(a), 0}, Neu{std::sin(a), std::cos(a), 0}, Neu{0, 0, 1}};
  const Mat ry{Neu{std::cos(b), 0, std::sin(b)}, Neu{0, 1, 0}, Neu{-std::sin(b), 0, std::cos(b)}};
  const Mat rx{Neu{1, 0, 0}, Neu{0, std::cos(g), -std::sin(g)}, Neu{0, std::sin(g), std::cos(g)}};
  return mul(rz, mul(ry, rx));
}

std::vector<Neu> prism_positions(const CalibrationSpec& spec, double beta_deg, double gamma_deg) {
  const Mat r = rig_rotation(spec.alpha_deg, beta_deg, gamma_deg);
  const Neu pivot = spec.pivot_m.value_or(Neu{0, 0, 0});
  const double az = spec.azimuth_deg * kRadPerDeg;
  const Neu x_pivot{spec.distance_m * std::cos(az), spec.distance_m * std::sin(az),
                    spec.pivot_height_m};
  std::vector<Neu> out;
  for (const auto& p : spec.prisms) {
    const Neu d = mat_vec(r, Neu{p.p_m[0] - pivot[0], p.p_m[1] - pivot[1], p.p_m[2] - pivot[2]});
    out.push_back(Neu{x_pivot[0] + d[0], x_pivot[1] + d[1], x_pivot[2] + d[2]});
  }
  return out;
}

PolarReading polar_of(const Neu& x, double omega_deg, int face) {
  PolarReading r;
  const double h = std::hypot(x[0], x[1]);
  r.s_m = std::sqrt(h * h + x[2] * x[2]);
  const double z_deg = std::atan2(h, x[2]) / kRadPerDeg;
  const double hz_deg = wrap360(std::atan2(x[1], x[0]) / kRadPerDeg - omega_deg);
  r.face = face;
  // Face II: the telescope transited, the alidade turned half a circle (conventions §2).
  r.hz_deg = face == 2 ? wrap360(hz_deg + 180.0) : hz_deg;
  r.v_deg = face == 2 ? 360.0 - z_deg : z_deg;
  return r;
}

std::vector<PolarReading> observe_position(const CalibrationSpec& spec, double beta_deg,
                                           double gamma_deg, std::mt19937_64* rng) {
  const auto xs = prism_positions(spec, beta_deg, gamma_deg);
  std::normal_distribution<double> unit(0.0, 1.0);
  auto n = [&] { return rng ? unit(*rng) : 0.0; };
  std::vector<PolarReading> out;
  auto point = [&](std::size_t i, int face) {
    PolarReading r = polar_of(xs[i], spec.omega_deg, face);
    r.prism = spec.prisms[i].id;
    const double z_rad = (face == 2 ? 360.0 - r.v_deg : r.v_deg) * kRadPerDeg;
    const double coll_deg = spec.collimation_arcsec * kDegPerArcsec / std::sin(z_rad);
    r.hz_deg = wrap360(r.hz_deg + (face == 2 ? -coll_deg : coll_deg) +
                       n() * spec.angle_sigma_arcsec * kDegPerArcsec);
    r.v_deg +=
        spec.index_error_arcsec * kDegPerArcsec + n() * spec.angle_sigma_arcsec * kDegPerArcsec;
    const double sigma_s_m = (spec.dist_sigma_mm + spec.dist_sigma_ppm * r.s_m * 1e-3) * 1e-3;
    r.s_m += n() * sigma_s_m;
    out.push_back(r);
  };
  for (std::size_t i = 0; i < xs.size(); ++i) point(i, 1);
  if (spec.face_two)
    for (std::size_t i = xs.size(); i-- > 0;) point(i, 2);
  return out;
}

PlatformTilt platform_tilt(double beta_deg, double gamma_deg) {
  const double b = beta_deg * kRadPerDeg, g = gamma_deg * kRadPerDeg;
  PlatformTilt t;
  t.x_deg = std::asin(-std::sin(b)) / kRadPerDeg;
  t.y_deg = std::asin(std::cos(b) * std::sin(g)) / kRadPerDeg;
  return t;
}

Status validate(CalibrationSpec& s) {
  auto bad = [](const std::string& m) { return fail(Errc::invalid_argument, "calibration: " + m); };
  if (s.sensor.empty()) return bad("'sensor' names no sensor");
  if (s.positions.empty()) return bad("no positions");
  if (!(s.move_s >= 0) || !(s.settle_s >= 0) || !(s.pointing_s > 0) || !(s.hold_s >= 0) ||
      !(s.start_s >= 0))
    return bad("move_s, settle_s, hold_s, start_s must be >= 0 and pointing_s > 0");
  if (!(s.motion_period_s > 0)) return bad("motion_period_s must be > 0");
  if (!(s.distance_m > 0)) return bad("station distance_m must be > 0");
  if (s.angle_sigma_arcsec < 0 || s.dist_sigma_mm < 0 || s.dist_sigma_ppm < 0)
    return bad("instrument sigmas must be >= 0");
  if (s.distance_unit != 0 && s.distance_unit != 6 && s.distance_unit != 8)
    return bad("distance_unit must be 0, 6 or 8 (GSI unit codes)");
  for (std::size_t k = 0; k < s.positions.size(); ++k) {
    const auto& p = s.positions[k];
    if (!(std::fabs(p.beta_deg) < 30) || !(std::fabs(p.gamma_deg) < 30))
      return bad(fmt::format("positions[{}]: pitch and roll must be within +-30 deg", k));
    if (p.settle_s && !(*p.settle_s >= 0))
      return bad(fmt::format("positions[{}]: settle_s must be >= 0", k));
  }
  if (s.prisms.empty()) {
    // The right-angle layout of docs/geodesy.md's test vector TV1.
    s.prisms = {{"P1", {0, 0, 0}}, {"P2", {0.2, 0, 0}}, {"P3", {0, 0.2, 0}}};
  }
  if (s.prisms.size() < 3) return bad("at least three prisms");
  std::set<std::string> ids;
  for (const auto& p : s.prisms) {
    if (p.id.empty() || p.id.size() > 16) return bad("a prism id must have 1 to 16 characters");
    for (char c : p.id)
      if (!std::isalnum(static_cast<unsigned char>(c)))
        return bad("prism id '" + p.id + "' must be letters and digits (GSI point id)");
    if (!ids.insert(p.id).second) return bad("prism id '" + p.id + "' twice");
  }
  if (!s.pivot_m) {
    Neu c{0, 0, 0};
    for (const auto& p : s.prisms)
      for (int i = 0; i < 3; ++i) c[i] += p.p_m[i] / static_cast<double>(s.prisms.size());
    s.pivot_m = c;
  }
  return {};
}

CalibrationRig::CalibrationRig(CalibrationSpec spec, std::uint64_t seed)
    : spec_(std::move(spec)), sched_(spec_.positions.size()) {
  // The instrument's noise is drawn once per position from the seed, so a job is the same
  // whatever the timing of a run.
  std::mt19937_64 rng(seed ^ 0x9e3779b97f4a7c15ULL);
  for (const auto& p : spec_.positions)
    pointings_.push_back(observe_position(spec_, p.beta_deg, p.gamma_deg, &rng));
  if (spec_.advance == RigAdvance::timed) {
    std::lock_guard lock(mu_);
    schedule_from(0, spec_.start_s);
    next_ = sched_.size();
  }
}

void CalibrationRig::schedule_from(std::size_t k, double move_start_s) {
  double t = move_start_s;
  for (std::size_t i = k; i < sched_.size(); ++i) {
    auto& s = sched_[i];
    s.move_start_s = t;
    s.settled_s = t + spec_.move_s;
    s.observe_start_s = s.settled_s + spec_.positions[i].settle_s.value_or(spec_.settle_s);
    s.observed_s = s.observe_start_s + spec_.pointing_s * static_cast<double>(pointings_[i].size());
    if (spec_.advance == RigAdvance::command) break;  // the next one waits for its command
    t = s.observed_s + spec_.hold_s;
  }
}

void CalibrationRig::start(std::int64_t mono_ns, std::int64_t utc_ns) {
  std::lock_guard lock(mu_);
  start_mono_ns_ = mono_ns;
  start_utc_ns_ = utc_ns;
}

int CalibrationRig::advance(double t_s) {
  std::lock_guard lock(mu_);
  if (next_ >= sched_.size()) return 0;
  double start = t_s;
  if (next_ > 0) start = std::max(start, sched_[next_ - 1].observed_s);
  schedule_from(next_, start);
  return static_cast<int>(++next_);
}

double CalibrationRig::t_s_of_mono(std::int64_t mono_ns) const {
  std::lock_guard lock(mu_);
  return static_cast<double>(mono_ns - start_mono_ns_) * 1e-9;
}
double CalibrationRig::t_s_of_utc(std::int64_t utc_ns) const {
  std::lock_guard lock(mu_);
  return static_cast<double>(utc_ns - start_utc_ns_) * 1e-9;
}
std::int64_t CalibrationRig::utc_of_t_s(double t_s) const {
  std::lock_guard lock(mu_);
  return start_utc_ns_ + static_cast<std::int64_t>(std::llround(t_s * 1e9));
}

CalibrationRig::Schedule CalibrationRig::schedule(std::size_t k) const {
  std::lock_guard lock(mu_);
  return sched_.at(k);
}

PlatformTilt CalibrationRig::state_at(double t_s) const {
  std::lock_guard lock(mu_);
  std::size_t k = sched_.size();
  for (std::size_t i = 0; i < sched_.size(); ++i)
    if (!std::isnan(sched_[i].move_start_s) && sched_[i].move_start_s <= t_s) k = i;
  if (k == sched_.size()) {
    PlatformTilt h = platform_tilt(spec_.home.beta_deg, spec_.home.gamma_deg);
    h.temperature_c = spec_.home.temperature_c;
    return h;
  }
  const RigPosition& to = spec_.positions[k];
  const Schedule& s = sched_[k];
  if (t_s >= s.settled_s) {
    PlatformTilt p = platform_tilt(to.beta_deg, to.gamma_deg);
    p.temperature_c = to.temperature_c;
    p.position = static_cast<int>(k) + 1;
    return p;
  }
  // Move phase: a smooth ramp from the previous position plus a wobble that vanishes at both
  // ends (the platform swings while it is being set).
  const RigPosition& from = k == 0 ? spec_.home : spec_.positions[k - 1];
  const double u = spec_.move_s > 0 ? (t_s - s.move_start_s) / spec_.move_s : 1.0;
  const double w = spec_.motion_amplitude_deg * std::sin(std::numbers::pi * u) *
                   std::sin(2 * std::numbers::pi * (t_s - s.move_start_s) / spec_.motion_period_s);
  const double beta = from.beta_deg + (to.beta_deg - from.beta_deg) * ramp(u) + w;
  const double gamma = from.gamma_deg + (to.gamma_deg - from.gamma_deg) * ramp(u) - 0.7 * w;
  PlatformTilt p = platform_tilt(beta, gamma);
  if (from.temperature_c && to.temperature_c)
    p.temperature_c = *from.temperature_c + (*to.temperature_c - *from.temperature_c) * u;
  else
    p.temperature_c = to.temperature_c;
  p.position = static_cast<int>(k) + 1;
  p.moving = true;
  return p;
}

std::vector<RigEvent> CalibrationRig::events_until(double t_s) const {
  std::lock_guard lock(mu_);
  std::vector<RigEvent> out;
  for (std::size_t k = 0; k < sched_.size(); ++k) {
    const auto& s = sched_[k];
    const int pos = static_cast<int>(k) + 1;
    for (const auto& [kind, t] : {std::pair{"moving", s.move_start_s},
                                  {"settled", s.settled_s},
                                  {"observed", s.observed_s}})
      if (!std::isnan(t) && t <= t_s) out.push_back({kind, pos, t});
  }
  if (!sched_.empty() && !std::isnan(sched_.back().observed_s) && sched_.back().observed_s <= t_s)
    out.push_back({"done", static_cast<int>(sched_.size()), sched_.back().observed_s});
  std::stable_sort(out.begin(), out.end(),
                   [](const RigEvent& a, const RigEvent& b) { return a.t_s < b.t_s; });
  return out;
}

double CalibrationRig::next_event_after(double t_s) const {
  std::lock_guard lock(mu_);
  double best = std::numeric_limits<double>::quiet_NaN();
  for (const auto& s : sched_)
    for (double t : {s.move_start_s, s.settled_s, s.observed_s})
      if (!std::isnan(t) && t > t_s && (std::isnan(best) || t < best)) best = t;
  return best;
}

std::vector<PolarReading> CalibrationRig::job_until(double t_s) const {
  std::lock_guard lock(mu_);
  std::vector<PolarReading> out;
  for (std::size_t k = 0; k < sched_.size(); ++k) {
    const auto& s = sched_[k];
    if (std::isnan(s.observed_s) || s.observed_s > t_s) break;
    for (std::size_t j = 0; j < pointings_[k].size(); ++j) {
      PolarReading r = pointings_[k][j];
      // The pointing's time is the middle of its slot.
      const double tp = s.observe_start_s + spec_.pointing_s * (static_cast<double>(j) + 0.5);
      r.utc_ns = start_utc_ns_ + static_cast<std::int64_t>(std::llround(tp * 1e9));
      out.push_back(std::move(r));
    }
  }
  return out;
}

}  // namespace plumb::sim
