// SPDX-License-Identifier: Apache-2.0
// Platform attitude (alpha, beta, gamma) from three prisms: the paper's method as corrected in
// docs/geodesy.md ("Corrected algorithm", eqs. 3-9), plus the forward model used to simulate it.
//
// THE SIGN CONVENTION (written once here; docs/conventions.md §3 is the contract):
//   x_TS(Pi) = x_TS(P1) + R p_i,  R = Rz(alpha) Ry(beta) Rx(gamma)  exactly as paper eq. 1,
//   acting on left-handed (N, E, U) triples; p_i in the platform frame PT (origin P1,
//   +N_PT towards P2, P3 at E_PT > 0).
//   alpha: azimuth of P1->P2 clockwise from N (from the circle zero when unoriented);
//   beta (pitch) > 0 when P2 (+N_PT end) is lower:  sin(beta) = -(U2 - U1) / S12;
//   gamma (roll) > 0 when the +E_PT end is higher: elevation of E_PT = asin(cos beta sin gamma).
//   Aerospace (right-handed NED) pitch = -beta, roll = -gamma. plumb outputs beta and gamma.
//   beta and gamma never depend on the circle orientation omega; only alpha does.
#pragma once

#include <optional>
#include <span>
#include <vector>

#include "plumb/model/geometry.hpp"
#include "plumb/model/observation.hpp"

namespace plumb::model {

// Yaw, pitch and roll of the platform in degrees (conventions §3).
struct Attitude {
  double alpha_deg = 0.0;  // yaw, (-180, 180]
  double beta_deg = 0.0;   // pitch, paper sign
  double gamma_deg = 0.0;  // roll, paper sign
  // false: omega was not given, alpha_deg is measured from the circle zero and is not an
  // azimuth. beta/gamma are valid either way.
  bool oriented = false;
};

// The three-prism solution with the quantities of eq. 9.
struct ThreePrismSolution {
  Attitude attitude;
  double s12_m = 0.0;      // |P2 - P1|
  double s13_m = 0.0;      // |P3 - P1| (erratum 10: the printed formula is garbled)
  double theta_deg = 0.0;  // angle N_PT -> P1P3 in the platform plane, (0, 180)
  Vec3 x_p1_m{};           // P1 in the (oriented) topocentric frame; = translation, erratum 4
  // NOTE: the paper's eq. 9 "control" N''3 = S13 cos(theta), E''3 = S13 sin(theta) is an
  // identity when S13 and theta come from the same observations (erratum 10): it checks
  // nothing. A real check needs independently known S12, S13, S23 — see rigid_fit.hpp.
};

// Limits below which the three-prism geometry is rejected instead of answered.
struct SolveOptions {
  double coincident_tol_m = 1e-4;  // two prisms closer than this are one point
  double min_sin_theta = 1e-3;     // |sin(theta)| below this: collinear (theta < 0.057 deg)
  double min_spacing_m = 0.01;     // S12, S13 and P3's distance from line P1P2 at least this
  // Observation-level functions also reject a spacing whose predicted first-order pitch or
  // roll sigma (docs/geodesy.md "Precision", level-sight formulas) exceeds this: the answer would
  // be noise. <= 0 disables the check.
  double max_predicted_sigma_deg = 1.0;
};

// Rotation matrix of paper eq. 1, R = Rz(alpha) Ry(beta) Rx(gamma) (angles in degrees).
Mat3 rotation_matrix(double alpha_deg, double beta_deg, double gamma_deg);
// The angles of a rotation matrix R = Rz Ry Rx (inverse of rotation_matrix; |beta| < 90 deg).
Attitude attitude_from_matrix(const Mat3& r);

// The corrected eqs. 4-9 on topocentric coordinates of P1, P2, P3 (omega already applied).
// The result's attitude.oriented is false; the observation-level function sets it.
GeoResult<ThreePrismSolution> solve_three_prisms(const Vec3& x1_m, const Vec3& x2_m,
                                                 const Vec3& x3_m,
                                                 const SolveOptions& options = {});

// The paper method from reduced observations of exactly the prisms "P1", "P2", "P3" (any order):
// eq. 3 with A = Hz + omega, then solve_three_prisms. Without omega the attitude is unoriented.
// `precision` feeds only the predicted-sigma spacing check.
GeoResult<ThreePrismSolution> solve_attitude(std::span<const ReducedObservation> observations,
                                             std::optional<double> omega_deg,
                                             const InstrumentPrecision& precision = {},
                                             const SolveOptions& options = {});

// Forward model (the simulator the tests and the planner use): the observations of a platform
// with the given attitude whose layout origin is at x_origin_m (topocentric, oriented), seen
// from an instrument with circle orientation omega_deg, on one face, noise-free.
// x_TS(p) = x_origin + R p (eq. 1), then the inverse of eq. 3.
std::vector<Observation> simulate_observations(const Attitude& truth, const Vec3& x_origin_m,
                                               std::span<const LayoutPoint> layout,
                                               double omega_deg, Face face);

// The three prism ids of the paper method.
inline constexpr const char* kPrism1 = "P1";
inline constexpr const char* kPrism2 = "P2";
inline constexpr const char* kPrism3 = "P3";

}  // namespace plumb::model
