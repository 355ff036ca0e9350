// SPDX-License-Identifier: Apache-2.0
// The corrected three-prism attitude (docs/geodesy.md "Corrected algorithm", eqs. 3-9) and the
// forward model x = x_P1 + R p (paper eq. 1) used as the simulator.
#include "plumb/model/attitude.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <string>

#include "geometry_math.hpp"
#include "plumb/model/precision.hpp"
#include "plumb/units.hpp"

namespace plumb::model {

using detail::cross;
using detail::norm;
using detail::sub;

Mat3 rotation_matrix(double alpha_deg, double beta_deg, double gamma_deg) {
  // Paper eq. 1: R = Rz(alpha) Ry(beta) Rx(gamma), multiplied out.
  const double ca = std::cos(units::deg_to_rad(alpha_deg));
  const double sa = std::sin(units::deg_to_rad(alpha_deg));
  const double cb = std::cos(units::deg_to_rad(beta_deg));
  const double sb = std::sin(units::deg_to_rad(beta_deg));
  const double cg = std::cos(units::deg_to_rad(gamma_deg));
  const double sg = std::sin(units::deg_to_rad(gamma_deg));
  return Mat3{Vec3{ca * cb, ca * sb * sg - sa * cg, ca * sb * cg + sa * sg},
              Vec3{sa * cb, sa * sb * sg + ca * cg, sa * sb * cg - ca * sg},
              Vec3{-sb, cb * sg, cb * cg}};
}

Attitude attitude_from_matrix(const Mat3& r) {
  // R00 = ca cb, R10 = sa cb, R20 = -sb, R21 = cb sg, R22 = cb cg (eq. 1 multiplied out).
  Attitude a;
  a.alpha_deg = units::rad_to_deg(std::atan2(r[1][0], r[0][0]));
  a.beta_deg = units::rad_to_deg(std::atan2(-r[2][0], std::hypot(r[0][0], r[1][0])));
  a.gamma_deg = units::rad_to_deg(std::atan2(r[2][1], r[2][2]));
  return a;
}

GeoResult<ThreePrismSolution> solve_three_prisms(const Vec3& x1_m, const Vec3& x2_m,
                                                 const Vec3& x3_m, const SolveOptions& options) {
  if (!detail::finite(x1_m) || !detail::finite(x2_m) || !detail::finite(x3_m)) {
    return fail(GeometryErrc::non_finite_value, "non-finite prism coordinates");
  }
  // Eq. 4 (errata 5, 6): differences to P1.
  const Vec3 d2 = sub(x2_m, x1_m);
  const Vec3 d3 = sub(x3_m, x1_m);
  const double s12_m = norm(d2);
  const double s13_m = norm(d3);
  const double s23_m = norm(sub(x3_m, x2_m));
  if (std::min({s12_m, s13_m, s23_m}) < options.coincident_tol_m) {
    return fail(GeometryErrc::coincident_prisms,
                "two prisms coincide (P1-P2 " + std::to_string(s12_m) + " m, P1-P3 " +
                    std::to_string(s13_m) + " m, P2-P3 " + std::to_string(s23_m) + " m)");
  }
  const double e3_m = norm(cross(d2, d3)) / s12_m;  // distance of P3 from the line P1P2
  if (e3_m / s13_m < options.min_sin_theta) {
    return fail(GeometryErrc::collinear_prisms,
                "P1, P2, P3 are collinear: the roll about their line is undetermined");
  }
  if (s12_m < options.min_spacing_m || s13_m < options.min_spacing_m ||
      e3_m < options.min_spacing_m) {
    return fail(GeometryErrc::spacing_too_small,
                "prism spacing below " + std::to_string(options.min_spacing_m) + " m (S12 " +
                    std::to_string(s12_m) + " m, S13 " + std::to_string(s13_m) +
                    " m, P3 off line P1P2 " + std::to_string(e3_m) + " m)");
  }

  // Eq. 4: alpha = atan2(dE2, dN2).
  const double alpha_rad = std::atan2(d2[1], d2[0]);
  const double ca = std::cos(alpha_rad), sa = std::sin(alpha_rad);
  // Eq. 5 (erratum 7): a2 = Rz(alpha)^T d2 = (H12, 0, dU2); beta = atan2(-dU2, H12).
  const double h12_m = ca * d2[0] + sa * d2[1];
  const double beta_rad = std::atan2(-d2[2], h12_m);
  const double cb = std::cos(beta_rad), sb = std::sin(beta_rad);
  // Eq. 6 (erratum 7): a3 = Rz(alpha)^T d3.
  const Vec3 a3{ca * d3[0] + sa * d3[1], -sa * d3[0] + ca * d3[1], d3[2]};
  // Eq. 7 (erratum 8): b3 = Ry(beta)^T a3.
  const Vec3 b3{cb * a3[0] - sb * a3[2], a3[1], sb * a3[0] + cb * a3[2]};
  if (b3[1] <= 0.0) {
    return fail(GeometryErrc::wrong_side,
                "P3 is on the -E_PT side of P1->P2 (E_PT is 90 deg clockwise from N_PT seen "
                "from above): relabel P2 and P3");
  }
  // Eq. 8 (erratum 9): U of Rx(gamma)^T b3 vanishes, gamma = atan2(b3_U, b3_E).
  const double gamma_rad = std::atan2(b3[2], b3[1]);
  const double cg = std::cos(gamma_rad), sg = std::sin(gamma_rad);
  // Eq. 9: p3 = Rx(gamma)^T b3 = (S13 cos theta, S13 sin theta, 0) — an identity, not a check.
  const double p3n_m = b3[0];
  const double p3e_m = cg * b3[1] + sg * b3[2];

  ThreePrismSolution sol;
  sol.attitude.alpha_deg = units::rad_to_deg(alpha_rad);
  sol.attitude.beta_deg = units::rad_to_deg(beta_rad);
  sol.attitude.gamma_deg = units::rad_to_deg(gamma_rad);
  sol.attitude.oriented = false;
  sol.s12_m = s12_m;
  sol.s13_m = s13_m;
  sol.theta_deg = units::rad_to_deg(std::atan2(p3e_m, p3n_m));
  sol.x_p1_m = x1_m;
  return sol;
}

namespace {

bool same_id(const std::string& a, const char* b) {
  const std::string_view bv(b);
  if (a.size() != bv.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (std::toupper(static_cast<unsigned char>(a[i])) !=
        std::toupper(static_cast<unsigned char>(bv[i]))) {
      return false;
    }
  }
  return true;
}

}  // namespace

GeoResult<ThreePrismSolution> solve_attitude(std::span<const ReducedObservation> observations,
                                             std::optional<double> omega_deg,
                                             const InstrumentPrecision& precision,
                                             const SolveOptions& options) {
  if (omega_deg && !std::isfinite(*omega_deg)) {
    return fail(GeometryErrc::non_finite_value, "non-finite circle orientation omega");
  }
  for (std::size_t i = 0; i < observations.size(); ++i) {
    for (std::size_t j = i + 1; j < observations.size(); ++j) {
      if (observations[i].prism == observations[j].prism) {
        return fail(GeometryErrc::duplicate_prism,
                    "prism '" + observations[i].prism +
                        "' appears twice (reduce_observations averages repeats)");
      }
    }
  }
  if (observations.size() < 3) {
    return fail(GeometryErrc::too_few_prisms, "the three-prism method needs P1, P2 and P3; got " +
                                                  std::to_string(observations.size()) +
                                                  " prism(s)");
  }
  const char* const ids[3] = {kPrism1, kPrism2, kPrism3};
  const ReducedObservation* p[3] = {nullptr, nullptr, nullptr};
  std::string extra;
  for (const ReducedObservation& o : observations) {
    bool known = false;
    for (int k = 0; k < 3; ++k) {
      if (same_id(o.prism, ids[k])) {
        if (p[k] != nullptr) {
          return fail(GeometryErrc::duplicate_prism,
                      "prisms '" + p[k]->prism + "' and '" + o.prism + "' are the same id");
        }
        p[k] = &o;
        known = true;
      }
    }
    if (!known) extra += (extra.empty() ? "'" : ", '") + o.prism + "'";
  }
  for (int k = 0; k < 3; ++k) {
    if (p[k] == nullptr) {
      return fail(GeometryErrc::missing_prism, std::string("prism ") + ids[k] +
                                                   " was not observed (the three-prism method "
                                                   "needs P1, P2, P3)");
    }
  }
  if (!extra.empty()) {
    return fail(GeometryErrc::unknown_prism,
                "the three-prism method uses only P1, P2, P3; also got " + extra +
                    " (give a layout to use more prisms)");
  }
  for (const ReducedObservation* o : p) {
    if (!std::isfinite(o->hz_deg) || !std::isfinite(o->v_deg) || !std::isfinite(o->s_m)) {
      return fail(GeometryErrc::non_finite_value, "prism '" + o->prism + "': non-finite value");
    }
    if (o->s_m <= 0.0) {
      return fail(GeometryErrc::non_positive_distance,
                  "prism '" + o->prism + "': slope distance must be > 0 m");
    }
  }
  const double omega = omega_deg.value_or(0.0);
  const Vec3 x1 = polar_to_neu(p[0]->hz_deg, p[0]->v_deg, p[0]->s_m, omega);
  const Vec3 x2 = polar_to_neu(p[1]->hz_deg, p[1]->v_deg, p[1]->s_m, omega);
  const Vec3 x3 = polar_to_neu(p[2]->hz_deg, p[2]->v_deg, p[2]->s_m, omega);
  auto sol = solve_three_prisms(x1, x2, x3, options);
  if (!sol) return sol;
  if (options.max_predicted_sigma_deg > 0.0) {
    if (auto ok = validate_precision(precision); !ok) return unexpected(std::move(ok).error());
    const LevelSightSigma pred = level_sight_sigma(*p[0], *p[1], *p[2], precision);
    const double worst_deg = std::max(pred.beta_deg, pred.gamma_deg);
    if (!(worst_deg <= options.max_predicted_sigma_deg)) {
      return fail(GeometryErrc::spacing_too_small,
                  "prism spacing too small for this distance: predicted 1-sigma pitch " +
                      std::to_string(pred.beta_deg) + " deg, roll " +
                      std::to_string(pred.gamma_deg) + " deg (limit " +
                      std::to_string(options.max_predicted_sigma_deg) + " deg)");
    }
  }
  sol->attitude.oriented = omega_deg.has_value();
  return sol;
}

std::vector<Observation> simulate_observations(const Attitude& truth, const Vec3& x_origin_m,
                                               std::span<const LayoutPoint> layout,
                                               double omega_deg, Face face) {
  const Mat3 r = rotation_matrix(truth.alpha_deg, truth.beta_deg, truth.gamma_deg);
  std::vector<Observation> out;
  out.reserve(layout.size());
  for (const LayoutPoint& lp : layout) {
    const Vec3 x = detail::add(x_origin_m, detail::mul(r, lp.p_m));  // eq. 1 with erratum 4
    out.push_back(neu_to_polar(x, omega_deg, face, lp.prism));
  }
  return out;
}

}  // namespace plumb::model
