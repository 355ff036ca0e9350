// SPDX-License-Identifier: Apache-2.0
// The geodetic side of a field-session position (docs/calibration.md "Gates", §5): face and
// repeat agreement, the platform attitude and its predicted sigma, and the geometry note
// that says what to change when the sigma gate fails.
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

}  // namespace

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

}  // namespace plumb::model::fs
