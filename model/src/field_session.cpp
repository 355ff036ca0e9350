// SPDX-License-Identifier: Apache-2.0
// Field calibration session computation (field_session.hpp; rules in docs/calibration.md).
#include "plumb/model/field_session.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "plumb/model/attitude.hpp"
#include "plumb/model/precision.hpp"
#include "plumb/model/rigid_fit.hpp"
#include "plumb/reading.hpp"
#include "plumb/units.hpp"

namespace plumb::model {
namespace {

constexpr double kNsPerS = 1e9;

std::string fmt_fixed(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// Signed difference a - b of two directions, in (-180, 180].
double angle_diff_deg(double a, double b) {
  double d = std::fmod(a - b, 360.0);
  if (d > 180.0) d -= 360.0;
  if (d <= -180.0) d += 360.0;
  return d;
}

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

void add_flag(PositionRow* row, PositionFlag f, std::string msg) {
  for (const auto& n : row->flags)
    if (n.flag == f) return;  // one note per flag
  row->flags.push_back({f, std::move(msg)});
}

struct Group {
  std::vector<const FileObservation*> obs;
};

// docs/calibration.md "Grouping": file times -> a gap > group_gap_s or a setup change starts a
// group; otherwise a group starts at a face-I pointing of the file's first prism after another
// prism was seen, or at a setup change.
std::vector<Group> group_by_times(const ObservationFile& f, double gap_s) {
  std::vector<Group> out;
  const FileObservation* prev = nullptr;
  for (const auto& o : f.observations) {
    const bool split = !prev || o.setup != prev->setup ||
                       static_cast<double>(*o.utc_ns - *prev->utc_ns) > gap_s * kNsPerS;
    if (split) out.emplace_back();
    out.back().obs.push_back(&o);
    prev = &o;
  }
  return out;
}

std::vector<Group> group_by_cycle(const ObservationFile& f) {
  std::vector<Group> out;
  if (f.observations.empty()) return out;
  const std::string& first = f.observations.front().point;
  bool other_seen = false;
  const FileObservation* prev = nullptr;
  for (const auto& o : f.observations) {
    const bool start =
        !prev || o.setup != prev->setup || (o.point == first && o.face == 1 && other_seen);
    if (start) {
      out.emplace_back();
      other_seen = false;
    }
    if (o.point != first) other_seen = true;
    out.back().obs.push_back(&o);
    prev = &o;
  }
  return out;
}

// Agreement of face I/II and of repeated same-face pointings of each prism
// (docs/calibration.md "Gates"): per prism and face, the range of the repeats against
// k sqrt(2) sigma; face I mean against reduced face II mean, k sigma sqrt(1/n1 + 1/n2).
void check_agreement(const Group& g, const FieldSessionOptions& opt, PositionRow* row) {
  std::map<std::string, std::vector<const FileObservation*>> by_prism;
  for (const auto* o : g.obs) by_prism[o->point].push_back(o);
  const double sa_deg = units::arcsec_to_deg(opt.precision.angle_arcsec);
  const double k = opt.agreement_k;
  for (const auto& [prism, list] : by_prism) {
    struct Face {
      std::vector<double> hz, v, s;
    } faces[2];
    for (const auto* o : list) {
      Face& f = faces[o->face == 2 ? 1 : 0];
      f.hz.push_back(o->face == 2 ? std::fmod(o->hz_deg + 180.0, 360.0) : o->hz_deg);
      f.v.push_back(o->face == 2 ? 360.0 - o->v_deg : o->v_deg);
      f.s.push_back(o->s_m);
    }
    double mean_s = 0;
    for (const auto* o : list) mean_s += o->s_m;
    mean_s /= static_cast<double>(list.size());
    const double ss_m = (opt.precision.dist_mm + opt.precision.dist_ppm * mean_s * 1e-3) * 1e-3;
    double mean[2][3] = {};
    for (int fi = 0; fi < 2; ++fi) {
      const Face& f = faces[fi];
      if (f.hz.empty()) continue;
      double hz_min = 0, hz_max = 0;
      for (double h : f.hz) {
        const double d = angle_diff_deg(h, f.hz[0]);
        hz_min = std::min(hz_min, d);
        hz_max = std::max(hz_max, d);
        mean[fi][0] += d;
      }
      mean[fi][0] = f.hz[0] + mean[fi][0] / static_cast<double>(f.hz.size());
      const auto [vmin, vmax] = std::minmax_element(f.v.begin(), f.v.end());
      const auto [smin, smax] = std::minmax_element(f.s.begin(), f.s.end());
      for (double x : f.v) mean[fi][1] += x / static_cast<double>(f.v.size());
      for (double x : f.s) mean[fi][2] += x / static_cast<double>(f.s.size());
      if (f.hz.size() < 2) continue;
      const double lim_a = k * std::sqrt(2.0) * sa_deg, lim_s = k * std::sqrt(2.0) * ss_m;
      const double r_hz = hz_max - hz_min, r_v = *vmax - *vmin, r_s = *smax - *smin;
      if (r_hz > lim_a || r_v > lim_a || r_s > lim_s)
        add_flag(row, PositionFlag::repeat_disagreement,
                 "prism " + prism + " face " + std::to_string(fi + 1) + ": " +
                     std::to_string(f.hz.size()) + " pointings spread " +
                     fmt_fixed(units::deg_to_arcsec(r_hz), 1) + "\" Hz, " +
                     fmt_fixed(units::deg_to_arcsec(r_v), 1) + "\" V, " + fmt_fixed(r_s * 1e3, 1) +
                     " mm; limit " + fmt_fixed(units::deg_to_arcsec(lim_a), 1) + "\" / " +
                     fmt_fixed(lim_s * 1e3, 1) + " mm (" + fmt_fixed(k, 0) + " sqrt2 sigma)");
    }
    if (faces[0].hz.empty() || faces[1].hz.empty()) continue;
    const double n1 = static_cast<double>(faces[0].hz.size());
    const double n2 = static_cast<double>(faces[1].hz.size());
    const double f = std::sqrt(1.0 / n1 + 1.0 / n2);
    const double d_hz = std::fabs(angle_diff_deg(mean[0][0], mean[1][0]));
    const double d_v = std::fabs(mean[0][1] - mean[1][1]);
    const double d_s = std::fabs(mean[0][2] - mean[1][2]);
    const double lim_a = k * sa_deg * f, lim_s = k * ss_m * f;
    if (d_hz > lim_a || d_v > lim_a || d_s > lim_s)
      add_flag(row, PositionFlag::face_disagreement,
               "prism " + prism + ": face I and II differ by " +
                   fmt_fixed(units::deg_to_arcsec(d_hz), 1) + "\" Hz, " +
                   fmt_fixed(units::deg_to_arcsec(d_v), 1) + "\" V, " + fmt_fixed(d_s * 1e3, 1) +
                   " mm; limit " + fmt_fixed(units::deg_to_arcsec(lim_a), 1) + "\" / " +
                   fmt_fixed(lim_s * 1e3, 1) + " mm (" + fmt_fixed(k, 0) + " sigma)");
  }
}

// What the technician can change when the sigma gate fails (docs/calibration.md §5,
// "Geometry"): the smallest prism spacing S against the mean sight distance D, the spacing
// that level sights need for the limit, S >= sqrt(2) sigma_angle D / limit, and how far the
// sights are from level (the distance error enters through cos z).
std::string geometry_note(const std::vector<ReducedObservation>& obs,
                          const FieldSessionOptions& opt, double tilt_deg) {
  struct P {
    double n, e, u;
  };
  std::vector<P> pts;
  double mean_s = 0.0, max_cos_z = 0.0;
  for (const auto& o : obs) {
    const double z = units::deg_to_rad(o.v_deg), hz = units::deg_to_rad(o.hz_deg);
    const double h = o.s_m * std::sin(z);
    pts.push_back({h * std::cos(hz), h * std::sin(hz), o.s_m * std::cos(z)});
    mean_s += o.s_m / static_cast<double>(obs.size());
    max_cos_z = std::max(max_cos_z, std::fabs(std::cos(z)));
  }
  double spacing = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < pts.size(); ++i)
    for (std::size_t j = i + 1; j < pts.size(); ++j)
      spacing = std::min(spacing,
                         std::hypot(pts[i].n - pts[j].n, pts[i].e - pts[j].e, pts[i].u - pts[j].u));
  if (pts.size() < 2 || !(mean_s > 0.0)) return "prisms too close for the distance";
  const double ratio_needed = std::sqrt(2.0) *
                              units::deg_to_rad(units::arcsec_to_deg(opt.precision.angle_arcsec)) /
                              units::deg_to_rad(opt.max_sigma_deg);
  const double steep_deg = units::rad_to_deg(std::asin(std::min(1.0, max_cos_z)));
  std::string note = "prisms " + fmt_fixed(spacing, 2) + " m apart at " + fmt_fixed(mean_s, 1) +
                     " m (" + fmt_fixed(spacing / mean_s, 3) + " x distance)";
  if (spacing / mean_s < ratio_needed) {
    note += ", too close for the distance: " + fmt_fixed(opt.max_sigma_deg, 4) +
            " deg needs at least " + fmt_fixed(ratio_needed, 3) + " x distance (" +
            fmt_fixed(ratio_needed * mean_s, 2) + " m here) with level sights";
  }
  note += "; sights up to " + fmt_fixed(steep_deg, 1) + " deg from level";
  if (steep_deg > 1.0) note += " (steep sights add the distance error: level the station)";
  // A tilted platform turns the distance error along the prism baselines into pitch/roll:
  // about sqrt(2) tan(tilt) sigma_dist / S (docs/calibration.md §5 "Geometry").
  const double sd_m = (opt.precision.dist_mm + opt.precision.dist_ppm * mean_s * 1e-3) * 1e-3;
  const double tilt_term_deg =
      units::rad_to_deg(std::sqrt(2.0) * std::tan(units::deg_to_rad(tilt_deg)) * sd_m / spacing);
  if (tilt_term_deg > 0.5 * opt.max_sigma_deg) {
    note += "; the platform's " + fmt_fixed(tilt_deg, 1) + " deg tilt adds up to " +
            fmt_fixed(tilt_term_deg, 4) +
            " deg from the distance error (widen the prisms or tilt less)";
  }
  return note;
}

void compute_geodetic(const Group& g, const FieldSessionOptions& opt, PositionRow* row) {
  std::vector<Observation> obs;
  for (const auto* o : g.obs) obs.push_back({o->point, o->hz_deg, o->v_deg, o->s_m, o->utc_ns});
  // Loose reduction tolerances: agreement is judged by check_agreement (a flag, overridable);
  // only gross blunders (0.5 deg, 5 cm) stop the reduction.
  ReductionOptions ro;
  ro.max_angle_spread_deg = 0.5;
  ro.max_distance_spread_m = 0.05;
  auto reduced = reduce_observations(obs, ro);
  if (!reduced) {
    row->attitude_error = reduced.error().message;
    add_flag(row, PositionFlag::no_attitude, "no geodetic attitude: " + row->attitude_error);
    return;
  }
  std::set<std::string> have;
  for (const auto& r : *reduced) have.insert(r.prism);
  if (opt.layout) {
    std::string missing;
    for (const auto& lp : *opt.layout)
      if (!have.count(lp.prism)) missing += (missing.empty() ? "" : ", ") + lp.prism;
    if (!missing.empty())
      add_flag(row, PositionFlag::missing_prism, "layout prism(s) not observed: " + missing);
    std::vector<ReducedObservation> known;
    for (const auto& r : *reduced)
      for (const auto& lp : *opt.layout)
        if (lp.prism == r.prism) known.push_back(r);
    FitOptions fo;
    fo.max_sigma_deg = -1.0;  // the sigma gate below decides, as a flag
    auto fit = fit_rigid(known, *opt.layout, opt.omega_deg, opt.precision, fo);
    row->method = "least_squares";
    if (!fit) {
      row->attitude_error = fit.error().message;
      add_flag(row, PositionFlag::no_attitude, "no geodetic attitude: " + row->attitude_error);
      return;
    }
    row->geodetic_alpha_deg = fit->attitude.alpha_deg;
    row->geodetic_pitch_deg = fit->attitude.beta_deg;
    row->geodetic_roll_deg = fit->attitude.gamma_deg;
    row->geodetic_pitch_sigma_deg = fit->sigma.beta_deg;
    row->geodetic_roll_sigma_deg = fit->sigma.gamma_deg;
  } else {
    std::string missing;
    for (const char* p : {kPrism1, kPrism2, kPrism3})
      if (!have.count(p)) missing += (missing.empty() ? "" : ", ") + std::string(p);
    row->method = "three_prism";
    if (!missing.empty()) {
      add_flag(row, PositionFlag::missing_prism,
               "prism(s) " + missing + " not observed (three-prism method needs P1, P2, P3)");
      row->attitude_error = "missing prism(s) " + missing;
      add_flag(row, PositionFlag::no_attitude, "no geodetic attitude: " + row->attitude_error);
      return;
    }
    std::vector<ReducedObservation> three;
    for (const auto& r : *reduced)
      if (r.prism == kPrism1 || r.prism == kPrism2 || r.prism == kPrism3) three.push_back(r);
    SolveOptions so;
    so.max_predicted_sigma_deg = -1.0;  // the sigma gate below decides, as a flag
    auto s = solve_attitude(three, opt.omega_deg, opt.precision, so);
    if (!s) {
      row->attitude_error = s.error().message;
      add_flag(row, PositionFlag::no_attitude, "no geodetic attitude: " + row->attitude_error);
      return;
    }
    auto sig = propagate_first_order(three, opt.omega_deg, opt.precision, so);
    if (!sig) {
      row->attitude_error = sig.error().message;
      add_flag(row, PositionFlag::no_attitude, "no geodetic attitude: " + row->attitude_error);
      return;
    }
    row->geodetic_alpha_deg = s->attitude.alpha_deg;
    row->geodetic_pitch_deg = s->attitude.beta_deg;
    row->geodetic_roll_deg = s->attitude.gamma_deg;
    row->geodetic_pitch_sigma_deg = sig->beta_deg;
    row->geodetic_roll_sigma_deg = sig->gamma_deg;
  }
  row->has_geodetic = true;
  const double worst = std::max(row->geodetic_pitch_sigma_deg, row->geodetic_roll_sigma_deg);
  if (worst > opt.max_sigma_deg)
    add_flag(row, PositionFlag::sigma_above_limit,
             "predicted geodetic sigma " + fmt_fixed(row->geodetic_pitch_sigma_deg, 4) + " / " +
                 fmt_fixed(row->geodetic_roll_sigma_deg, 4) +
                 " deg (pitch / roll) above the limit " + fmt_fixed(opt.max_sigma_deg, 4) +
                 " deg: " +
                 geometry_note(*reduced, opt,
                               std::hypot(row->geodetic_pitch_deg, row->geodetic_roll_deg)) +
                 " (docs/calibration.md §5)");
}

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

SpreadCheck check_spread(const std::vector<PositionRow>& rows, const FieldSessionOptions& opt) {
  SpreadCheck c;
  std::vector<const PositionRow*> use;
  for (const auto& r : rows)
    if (r.usable()) use.push_back(&r);
  double sg2 = 0;
  for (const auto* r : use)
    sg2 += 0.5 * (r->geodetic_pitch_sigma_deg * r->geodetic_pitch_sigma_deg +
                  r->geodetic_roll_sigma_deg * r->geodetic_roll_sigma_deg);
  if (!use.empty()) sg2 /= static_cast<double>(use.size());
  c.noise_deg = std::sqrt(sg2 + opt.sensor_noise_deg * opt.sensor_noise_deg);
  c.required_min_deg = opt.spread_factor * c.noise_deg;
  if (use.size() >= 2) {
    Eigen::Vector2d m = Eigen::Vector2d::Zero();
    for (const auto* r : use) m += Eigen::Vector2d(r->measured_pitch_deg, r->measured_roll_deg);
    m /= static_cast<double>(use.size());
    Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
    for (const auto* r : use) {
      const Eigen::Vector2d d = Eigen::Vector2d(r->measured_pitch_deg, r->measured_roll_deg) - m;
      cov += d * d.transpose();
    }
    cov /= static_cast<double>(use.size());  // as the estimator (calibration.cpp)
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);
    c.spread_min_deg = std::sqrt(std::max(0.0, eig.eigenvalues()(0)));
    c.spread_max_deg = std::sqrt(std::max(0.0, eig.eigenvalues()(1)));
  }
  const std::string need = "separating the yaw from the offsets needs a spread above " +
                           fmt_fixed(c.required_min_deg, 4) + " deg in every direction (" +
                           fmt_fixed(opt.spread_factor, 0) + " x the per-position noise " +
                           fmt_fixed(c.noise_deg, 4) +
                           " deg from the geodetic sigma and the sensor noise class)";
  if (use.size() < 3) {
    c.ok = false;
    c.message =
        std::to_string(use.size()) + " usable position(s): the yaw needs at least 3; " + need;
  } else if (!(c.spread_min_deg > c.required_min_deg)) {
    c.ok = false;
    c.message = "tilt spread " + fmt_fixed(c.spread_min_deg, 4) + " deg in the least-spread " +
                "direction (" + fmt_fixed(c.spread_max_deg, 4) + " deg in the other): " + need +
                "; tilt the platform in more directions";
  } else {
    c.ok = true;
    c.message = "tilt spread " + fmt_fixed(c.spread_min_deg, 4) + " / " +
                fmt_fixed(c.spread_max_deg, 4) + " deg, above the required " +
                fmt_fixed(c.required_min_deg, 4) + " deg";
  }
  return c;
}

Status validate(std::span<const std::int64_t> marks, const FieldSessionOptions& o) {
  if (marks.empty()) return fail(Errc::invalid_argument, "the session has no marks");
  for (std::size_t i = 1; i < marks.size(); ++i)
    if (marks[i] <= marks[i - 1])
      return fail(Errc::invalid_argument,
                  "marks are not increasing (mark " + std::to_string(i + 1) + ")");
  auto pos = [](double v) { return std::isfinite(v) && v > 0; };
  if (!pos(o.window_s)) return fail(Errc::invalid_argument, "window_s must be > 0");
  if (!pos(o.movement_k)) return fail(Errc::invalid_argument, "movement_k must be > 0");
  if (!pos(o.sensor_noise_deg)) return fail(Errc::invalid_argument, "sensor_noise_deg must be > 0");
  if (!pos(o.max_sigma_deg)) return fail(Errc::invalid_argument, "max_sigma_deg must be > 0");
  if (!pos(o.agreement_k)) return fail(Errc::invalid_argument, "agreement_k must be > 0");
  if (!pos(o.group_gap_s)) return fail(Errc::invalid_argument, "group_gap_s must be > 0");
  if (!pos(o.mark_tolerance_s)) return fail(Errc::invalid_argument, "mark_tolerance_s must be > 0");
  if (!pos(o.spread_factor)) return fail(Errc::invalid_argument, "spread_factor must be > 0");
  if (auto p = validate_precision(o.precision); !p)
    return fail(Errc::invalid_argument, p.error().message);
  return {};
}

}  // namespace

const char* to_string(WindowPlacement p) noexcept {
  switch (p) {
    case WindowPlacement::before:
      return "before";
    case WindowPlacement::centered:
      return "centered";
    case WindowPlacement::after:
      return "after";
  }
  return "before";
}

const char* to_string(GroupingRule r) noexcept {
  return r == GroupingRule::file_times ? "file_times" : "marks";
}

namespace {
constexpr PositionFlag kAllFlags[] = {
    PositionFlag::sigma_above_limit, PositionFlag::platform_moved,
    PositionFlag::face_disagreement, PositionFlag::repeat_disagreement,
    PositionFlag::missing_prism,     PositionFlag::unmatched_group,
    PositionFlag::no_attitude,       PositionFlag::no_readings,
    PositionFlag::readings_excluded};
}  // namespace

const char* to_string(PositionFlag f) noexcept {
  switch (f) {
    case PositionFlag::sigma_above_limit:
      return "sigma_above_limit";
    case PositionFlag::platform_moved:
      return "platform_moved";
    case PositionFlag::face_disagreement:
      return "face_disagreement";
    case PositionFlag::repeat_disagreement:
      return "repeat_disagreement";
    case PositionFlag::missing_prism:
      return "missing_prism";
    case PositionFlag::unmatched_group:
      return "unmatched_group";
    case PositionFlag::no_attitude:
      return "no_attitude";
    case PositionFlag::no_readings:
      return "no_readings";
    case PositionFlag::readings_excluded:
      return "readings_excluded";
  }
  return "unknown";
}

std::optional<PositionFlag> position_flag_from_string(std::string_view s) noexcept {
  for (PositionFlag f : kAllFlags)
    if (s == to_string(f)) return f;
  return std::nullopt;
}

Result<FieldSessionTable> compute_field_session(std::string_view file_bytes,
                                                std::string_view file_name,
                                                ObservationFormat format,
                                                std::span<const std::int64_t> marks_utc_ns,
                                                std::span<const SessionReading> readings,
                                                const FieldSessionOptions& options) {
  auto f = parse_observation_file(file_bytes, file_name, format);
  if (!f) return unexpected(f.error());
  return compute_field_session(*f, marks_utc_ns, readings, options);
}

Result<FieldSessionTable> compute_field_session(const ObservationFile& file,
                                                std::span<const std::int64_t> marks,
                                                std::span<const SessionReading> readings,
                                                const FieldSessionOptions& opt) {
  if (auto v = validate(marks, opt); !v) return unexpected(v.error());
  if (file.observations.empty())
    return fail(Errc::invalid_argument, "the file holds no polar observation");
  if (opt.layout) {
    auto lv = validate_layout(*opt.layout);
    if (!lv) return fail(Errc::invalid_argument, "layout: " + lv.error().message);
  }
  FieldSessionTable t;
  t.format = file.format;
  t.file_warnings = file.warnings;
  std::vector<Group> groups;
  const std::size_t m = marks.size();
  if (file.times_in_file) {
    t.grouping = GroupingRule::file_times;
    for (std::size_t i = 1; i < file.observations.size(); ++i)
      if (*file.observations[i].utc_ns < *file.observations[i - 1].utc_ns)
        return fail(Errc::invalid_argument, "block times go backwards at line " +
                                                std::to_string(file.observations[i].line) +
                                                ": the file cannot be grouped by its times");
    groups = group_by_times(file, opt.group_gap_s);
    if (groups.size() != m)
      return fail(
          Errc::invalid_argument,
          "the file has " + std::to_string(groups.size()) +
              " groups by its block times (a gap of more than " +
              fmt_fixed(opt.group_gap_s, opt.group_gap_s == std::round(opt.group_gap_s) ? 0 : 1) +
              " s or a new setup starts a group), the " + "session has " + std::to_string(m) +
              " marks: they must match one to one (docs/calibration.md \"Grouping\")");
    std::vector<double> offsets;
    for (std::size_t i = 0; i < m; ++i) {
      double mean = 0;
      for (const auto* o : groups[i].obs)
        mean += static_cast<double>(*o->utc_ns - groups[i].obs.front()->utc_ns.value());
      mean /= static_cast<double>(groups[i].obs.size());
      offsets.push_back(
          (static_cast<double>(groups[i].obs.front()->utc_ns.value() - marks[i]) + mean) / kNsPerS);
    }
    t.clock_offset_s = median(offsets);
    t.grouping_note =
        std::to_string(m) + " groups from the file's block times (gap > " +
        fmt_fixed(opt.group_gap_s, opt.group_gap_s == std::round(opt.group_gap_s) ? 0 : 1) +
        " s or a new setup), matched to the " + std::to_string(m) +
        " marks in order; file clock - mark = " + fmt_fixed(*t.clock_offset_s, 1) + " s (median)";
  } else {
    t.grouping = GroupingRule::marks;
    groups = group_by_cycle(file);
    if (groups.size() != m)
      return fail(
          Errc::invalid_argument,
          "the file has no block times; grouped by its pointing sequence (a new "
          "position starts at a face-I pointing of " +
              file.observations.front().point + " after other prisms, or at a new setup) it has " +
              std::to_string(groups.size()) + " groups, the session has " + std::to_string(m) +
              " marks: they must match one to one (docs/calibration.md \"Grouping\")");
    t.grouping_note = std::to_string(m) + " groups from the pointing sequence (the file has no " +
                      "block times), matched to the " + std::to_string(m) +
                      " marks in order; the marks give each position's time";
  }

  for (std::size_t i = 0; i < m; ++i) {
    PositionRow row;
    row.index = i;
    row.id = std::to_string(i + 1);
    row.mark_utc_ns = marks[i];
    const Group& g = groups[i];
    row.n_observations = g.obs.size();
    row.first_line = g.obs.front()->line;
    row.last_line = g.obs.back()->line;
    if (t.grouping == GroupingRule::file_times) {
      double mean = 0;
      for (const auto* o : g.obs)
        mean += static_cast<double>(*o->utc_ns - g.obs.front()->utc_ns.value());
      mean /= static_cast<double>(g.obs.size());
      row.file_time_utc_ns = g.obs.front()->utc_ns.value() + std::llround(mean);
      const double resid =
          static_cast<double>(*row.file_time_utc_ns - marks[i]) / kNsPerS - *t.clock_offset_s;
      if (std::fabs(resid) > opt.mark_tolerance_s)
        add_flag(&row, PositionFlag::unmatched_group,
                 "file lines " + std::to_string(row.first_line) + "-" +
                     std::to_string(row.last_line) + ": group time differs from mark " + row.id +
                     " by " + fmt_fixed(resid, 0) + " s after the clock offset (limit " +
                     fmt_fixed(opt.mark_tolerance_s, 0) + " s): it matches no mark");
    }
    check_agreement(g, opt, &row);
    compute_geodetic(g, opt, &row);
    compute_measured(readings, opt, &row);
    t.positions.push_back(std::move(row));
  }
  t.spread = check_spread(t.positions, opt);
  return t;
}

std::vector<GateFailure> failed_gates(const FieldSessionTable& table,
                                      std::span<const std::string> overridden) {
  auto is_over = [&](std::string_view f) {
    return std::find(overridden.begin(), overridden.end(), f) != overridden.end();
  };
  std::vector<GateFailure> out;
  for (const auto& r : table.positions)
    for (const auto& n : r.flags) {
      const char* name = to_string(n.flag);
      if (is_over(name)) continue;
      out.push_back({r.index, name, "position " + r.id + ": " + name + ": " + n.message});
    }
  if (!table.spread.ok && !is_over("tilt_spread_too_small"))
    out.push_back({std::nullopt, "tilt_spread_too_small",
                   "session: tilt_spread_too_small: " + table.spread.message});
  return out;
}

std::vector<CalibrationSession> to_calibration_sessions(const FieldSessionTable& table) {
  std::vector<CalibrationSession> out;
  for (const auto& r : table.positions) {
    if (!r.usable()) continue;
    CalibrationSession s;
    s.id = r.id;
    s.measured_pitch_deg = r.measured_pitch_deg;
    s.measured_roll_deg = r.measured_roll_deg;
    s.geodetic_pitch_deg = r.geodetic_pitch_deg;
    s.geodetic_roll_deg = r.geodetic_roll_deg;
    s.measured_pitch_std_deg = r.measured_pitch_std_deg;
    s.measured_roll_std_deg = r.measured_roll_std_deg;
    s.geodetic_pitch_sigma_deg = r.geodetic_pitch_sigma_deg;
    s.geodetic_roll_sigma_deg = r.geodetic_roll_sigma_deg;
    s.temperature_c = r.temperature_c;
    out.push_back(std::move(s));
  }
  return out;
}

std::string to_solve_csv(const FieldSessionTable& table) {
  bool temps = false;
  for (const auto& r : table.positions)
    if (r.usable()) temps = true;
  for (const auto& r : table.positions)
    if (r.usable() && !r.temperature_c) temps = false;
  std::string out =
      "session,measured_pitch_deg,measured_roll_deg,geodetic_pitch_deg,geodetic_roll_deg,"
      "geodetic_pitch_sigma_deg,geodetic_roll_sigma_deg,measured_pitch_std_deg,"
      "measured_roll_std_deg";
  out += temps ? ",temperature_c\n" : "\n";
  auto num = [](double v) { return fmt_fixed(v, 9); };
  for (const auto& r : table.positions) {
    if (!r.usable()) continue;
    out += r.id + "," + num(r.measured_pitch_deg) + "," + num(r.measured_roll_deg) + "," +
           num(r.geodetic_pitch_deg) + "," + num(r.geodetic_roll_deg) + "," +
           num(r.geodetic_pitch_sigma_deg) + "," + num(r.geodetic_roll_sigma_deg) + "," +
           num(r.measured_pitch_std_deg) + "," + num(r.measured_roll_std_deg);
    if (temps) out += "," + fmt_fixed(*r.temperature_c, 4);
    out += "\n";
  }
  return out;
}

namespace {
using json = nlohmann::ordered_json;
json opt_num(const std::optional<double>& v) { return v ? json(*v) : json(nullptr); }
}  // namespace

std::string to_json(const FieldSessionTable& t) {
  json j;
  j["grouping"] = to_string(t.grouping);
  j["grouping_note"] = t.grouping_note;
  j["clock_offset_s"] = opt_num(t.clock_offset_s);
  j["format"] = to_string(t.format);
  json w = json::array();
  for (const auto& x : t.file_warnings) w.push_back({{"line", x.line}, {"message", x.message}});
  j["warnings"] = w;
  j["spread"] = {{"ok", t.spread.ok},
                 {"spread_min_deg", t.spread.spread_min_deg},
                 {"spread_max_deg", t.spread.spread_max_deg},
                 {"noise_deg", t.spread.noise_deg},
                 {"required_min_deg", t.spread.required_min_deg},
                 {"message", t.spread.message}};
  json ps = json::array();
  for (const auto& r : t.positions) {
    json flags = json::array(), notes = json::array();
    for (const auto& n : r.flags) {
      flags.push_back(to_string(n.flag));
      notes.push_back({{"flag", to_string(n.flag)}, {"message", n.message}});
    }
    json p;
    p["position"] = r.index + 1;
    p["id"] = r.id;
    p["usable"] = r.usable();
    p["mark_utc_ns"] = r.mark_utc_ns;
    p["file_time_utc_ns"] = r.file_time_utc_ns ? json(*r.file_time_utc_ns) : json(nullptr);
    p["first_line"] = r.first_line;
    p["last_line"] = r.last_line;
    p["n_observations"] = r.n_observations;
    p["method"] = r.method;
    p["has_geodetic"] = r.has_geodetic;
    p["geodetic_alpha_deg"] = r.geodetic_alpha_deg;
    p["geodetic_pitch_deg"] = r.geodetic_pitch_deg;
    p["geodetic_roll_deg"] = r.geodetic_roll_deg;
    p["geodetic_pitch_sigma_deg"] = r.geodetic_pitch_sigma_deg;
    p["geodetic_roll_sigma_deg"] = r.geodetic_roll_sigma_deg;
    p["attitude_error"] = r.attitude_error;
    p["measured_pitch_deg"] = r.measured_pitch_deg;
    p["measured_roll_deg"] = r.measured_roll_deg;
    p["measured_pitch_std_deg"] = r.measured_pitch_std_deg;
    p["measured_roll_std_deg"] = r.measured_roll_std_deg;
    p["diff_pitch_deg"] = r.diff_pitch_deg();
    p["diff_roll_deg"] = r.diff_roll_deg();
    p["n"] = r.n_used;
    p["n_window"] = r.n_window;
    p["n_bad_quality"] = r.n_bad_quality;
    p["n_moving"] = r.n_moving;
    p["window_start_utc_ns"] = r.window_start_utc_ns;
    p["window_end_utc_ns"] = r.window_end_utc_ns;
    p["temperature_c"] = opt_num(r.temperature_c);
    p["flags"] = flags;
    p["flag_notes"] = notes;
    ps.push_back(std::move(p));
  }
  j["positions"] = ps;
  return j.dump();
}

Result<FieldSessionTable> field_session_from_json(std::string_view text) {
  const json j = json::parse(text.begin(), text.end(), nullptr, false);
  if (j.is_discarded() || !j.is_object())
    return fail(Errc::parse_error, "field session table: not a JSON object");
  try {
    FieldSessionTable t;
    t.grouping = j.at("grouping").get<std::string>() == "file_times" ? GroupingRule::file_times
                                                                     : GroupingRule::marks;
    t.grouping_note = j.at("grouping_note").get<std::string>();
    if (!j.at("clock_offset_s").is_null()) t.clock_offset_s = j.at("clock_offset_s").get<double>();
    const auto fmt = observation_format_from_string(j.at("format").get<std::string>());
    if (!fmt) return fail(Errc::parse_error, "field session table: unknown format");
    t.format = *fmt;
    for (const auto& w : j.at("warnings"))
      t.file_warnings.push_back(
          {w.at("line").get<std::size_t>(), w.at("message").get<std::string>()});
    const json& s = j.at("spread");
    t.spread.ok = s.at("ok").get<bool>();
    t.spread.spread_min_deg = s.at("spread_min_deg").get<double>();
    t.spread.spread_max_deg = s.at("spread_max_deg").get<double>();
    t.spread.noise_deg = s.at("noise_deg").get<double>();
    t.spread.required_min_deg = s.at("required_min_deg").get<double>();
    t.spread.message = s.at("message").get<std::string>();
    for (const auto& p : j.at("positions")) {
      PositionRow r;
      r.index = p.at("position").get<std::size_t>() - 1;
      r.id = p.at("id").get<std::string>();
      r.mark_utc_ns = p.at("mark_utc_ns").get<std::int64_t>();
      if (!p.at("file_time_utc_ns").is_null())
        r.file_time_utc_ns = p.at("file_time_utc_ns").get<std::int64_t>();
      r.first_line = p.at("first_line").get<std::size_t>();
      r.last_line = p.at("last_line").get<std::size_t>();
      r.n_observations = p.at("n_observations").get<std::size_t>();
      r.method = p.at("method").get<std::string>();
      r.has_geodetic = p.at("has_geodetic").get<bool>();
      r.geodetic_alpha_deg = p.at("geodetic_alpha_deg").get<double>();
      r.geodetic_pitch_deg = p.at("geodetic_pitch_deg").get<double>();
      r.geodetic_roll_deg = p.at("geodetic_roll_deg").get<double>();
      r.geodetic_pitch_sigma_deg = p.at("geodetic_pitch_sigma_deg").get<double>();
      r.geodetic_roll_sigma_deg = p.at("geodetic_roll_sigma_deg").get<double>();
      r.attitude_error = p.at("attitude_error").get<std::string>();
      r.measured_pitch_deg = p.at("measured_pitch_deg").get<double>();
      r.measured_roll_deg = p.at("measured_roll_deg").get<double>();
      r.measured_pitch_std_deg = p.at("measured_pitch_std_deg").get<double>();
      r.measured_roll_std_deg = p.at("measured_roll_std_deg").get<double>();
      r.n_used = p.at("n").get<std::size_t>();
      r.n_window = p.at("n_window").get<std::size_t>();
      r.n_bad_quality = p.at("n_bad_quality").get<std::size_t>();
      r.n_moving = p.at("n_moving").get<std::size_t>();
      r.window_start_utc_ns = p.at("window_start_utc_ns").get<std::int64_t>();
      r.window_end_utc_ns = p.at("window_end_utc_ns").get<std::int64_t>();
      if (!p.at("temperature_c").is_null()) r.temperature_c = p.at("temperature_c").get<double>();
      for (const auto& n : p.at("flag_notes")) {
        const auto f = position_flag_from_string(n.at("flag").get<std::string>());
        if (!f) return fail(Errc::parse_error, "field session table: unknown flag");
        r.flags.push_back({*f, n.at("message").get<std::string>()});
      }
      t.positions.push_back(std::move(r));
    }
    return t;
  } catch (const json::exception& e) {
    return fail(Errc::parse_error, std::string("field session table: ") + e.what());
  }
}

}  // namespace plumb::model
