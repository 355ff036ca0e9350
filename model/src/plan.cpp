// SPDX-License-Identifier: Apache-2.0
// Survey planner: first-order pitch/roll sigma over spacings and distances (corrected paper
// Fig. 5) and the minimum spacing for a target precision, by bisection.
#include "plumb/model/plan.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "plumb/model/attitude.hpp"
#include "plumb/model/precision.hpp"
#include "plumb/units.hpp"

namespace plumb::model {
namespace {

// The planner's own solve limits: it explores small spacings on purpose.
SolveOptions planning_solve_options() {
  SolveOptions o;
  o.coincident_tol_m = 1e-9;
  o.min_spacing_m = 0.0;
  o.max_predicted_sigma_deg = 0.0;
  return o;
}

GeoResult<bool> check_geometry(double distance_m, double spacing_m) {
  if (!std::isfinite(distance_m) || !std::isfinite(spacing_m)) {
    return fail(GeometryErrc::non_finite_value, "planner: non-finite distance or spacing");
  }
  if (distance_m <= 0.0 || spacing_m <= 0.0) {
    return fail(GeometryErrc::non_positive_distance, "planner: distance and spacing must be > 0 m");
  }
  if (spacing_m > 0.5 * distance_m) {
    return fail(GeometryErrc::invalid_argument,
                "planner: spacing " + std::to_string(spacing_m) + " m exceeds half the distance " +
                    std::to_string(distance_m) + " m (outside the planning geometry)");
  }
  return true;
}

double approx_sigma_deg(double distance_m, double spacing_m, const InstrumentPrecision& p) {
  // docs/geodesy.md "Precision": sigma_beta ~ sigma_gamma ~ sqrt(2) D sigma_z / S.
  return units::rad_to_deg(std::sqrt(2.0) * distance_m * units::arcsec_to_rad(p.angle_arcsec) /
                           spacing_m);
}

}  // namespace

std::vector<Observation> plan_observations(double distance_m, double spacing_m,
                                           const PlanOptions& options) {
  const LayoutPoint layout[3] = {{kPrism1, {0.0, 0.0, 0.0}},
                                 {kPrism2, {spacing_m, 0.0, 0.0}},
                                 {kPrism3, {0.0, spacing_m, 0.0}}};
  Attitude level;
  level.alpha_deg = options.alpha_deg;
  // Centroid (S/3, S/3, 0) of the layout at (D, 0, 0): x_P1 = (D, 0, 0) - R c (eq. 1).
  const Mat3 r = rotation_matrix(level.alpha_deg, 0.0, 0.0);
  const double c_m = spacing_m / 3.0;
  const Vec3 x_p1_m{distance_m - (r[0][0] + r[0][1]) * c_m, -(r[1][0] + r[1][1]) * c_m, 0.0};
  return simulate_observations(level, x_p1_m, layout, 0.0, Face::one);
}

GeoResult<PlanPoint> plan_point(double distance_m, double spacing_m,
                                const InstrumentPrecision& precision, const PlanOptions& options) {
  if (auto ok = check_geometry(distance_m, spacing_m); !ok)
    return unexpected(std::move(ok).error());
  if (!std::isfinite(options.alpha_deg)) {
    return fail(GeometryErrc::non_finite_value, "planner: non-finite alpha");
  }
  const auto obs = plan_observations(distance_m, spacing_m, options);
  auto reduced = reduce_observations(obs);
  if (!reduced) return unexpected(std::move(reduced).error());
  auto sig = propagate_first_order(*reduced, 0.0, precision, planning_solve_options());
  if (!sig) return unexpected(std::move(sig).error());
  PlanPoint pt;
  pt.distance_m = distance_m;
  pt.spacing_m = spacing_m;
  pt.sigma_alpha_deg = sig->alpha_deg;
  pt.sigma_beta_deg = sig->beta_deg;
  pt.sigma_gamma_deg = sig->gamma_deg;
  pt.approx_deg = approx_sigma_deg(distance_m, spacing_m, precision);
  return pt;
}

GeoResult<std::vector<PlanPoint>> plan_grid(std::span<const double> distances_m,
                                            std::span<const double> spacings_m,
                                            const InstrumentPrecision& precision,
                                            const PlanOptions& options) {
  if (distances_m.empty() || spacings_m.empty()) {
    return fail(GeometryErrc::invalid_argument, "planner: no distances or no spacings");
  }
  std::vector<PlanPoint> out;
  for (double d : distances_m) {
    for (double s : spacings_m) {
      auto pt = plan_point(d, s, precision, options);
      if (!pt) return unexpected(std::move(pt).error());
      out.push_back(*pt);
    }
  }
  return out;
}

GeoResult<MinSpacing> min_spacing(double distance_m, double target_deg,
                                  const InstrumentPrecision& precision,
                                  const PlanOptions& options) {
  if (!std::isfinite(target_deg) || target_deg <= 0.0) {
    return fail(GeometryErrc::invalid_argument, "planner: target sigma must be > 0 deg");
  }
  if (auto ok = validate_precision(precision); !ok) return unexpected(std::move(ok).error());
  if (precision.angle_arcsec <= 0.0) {
    return fail(GeometryErrc::invalid_precision,
                "planner: with level sights only the angle sigma matters; it must be > 0");
  }
  if (auto ok = check_geometry(distance_m, 0.5 * distance_m); !ok) {
    return unexpected(std::move(ok).error());
  }
  // sigma(S) falls monotonically (~1/S); bisect in log S between 1e-6 D and D/2.
  enum Which { kBeta, kGamma };
  auto solve = [&](Which which) -> GeoResult<double> {
    auto excess = [&](double s_m) -> GeoResult<double> {
      auto pt = plan_point(distance_m, s_m, precision, options);
      if (!pt) return unexpected(std::move(pt).error());
      return (which == kBeta ? pt->sigma_beta_deg : pt->sigma_gamma_deg) - target_deg;
    };
    double lo = 1e-6 * distance_m, hi = 0.5 * distance_m;
    auto f_hi = excess(hi);
    if (!f_hi) return unexpected(std::move(f_hi).error());
    if (*f_hi > 0.0) {
      return fail(GeometryErrc::spacing_too_small,
                  "planner: even a spacing of half the distance (" + std::to_string(hi) +
                      " m) gives more than " + std::to_string(target_deg) + " deg");
    }
    while (hi / lo > 1.0 + 1e-9) {
      const double mid = std::sqrt(lo * hi);
      auto f = excess(mid);
      if (!f) return unexpected(std::move(f).error());
      (*f > 0.0 ? lo : hi) = mid;
    }
    return hi;
  };
  auto sb = solve(kBeta);
  if (!sb) return unexpected(std::move(sb).error());
  auto sg = solve(kGamma);
  if (!sg) return unexpected(std::move(sg).error());
  MinSpacing out;
  out.distance_m = distance_m;
  out.target_deg = target_deg;
  out.spacing_beta_m = *sb;
  out.spacing_gamma_m = *sg;
  out.spacing_m = std::max(*sb, *sg);
  out.approx_m = units::rad_to_deg(std::sqrt(2.0) * distance_m *
                                   units::arcsec_to_rad(precision.angle_arcsec)) /
                 target_deg;
  return out;
}

}  // namespace plumb::model
