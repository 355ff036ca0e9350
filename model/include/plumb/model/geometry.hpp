// SPDX-License-Identifier: Apache-2.0
// Geometry vocabulary (typed errors, N-E-U vectors) and the reduction of total-station
// observations.
//
// Frames and signs are those of docs/conventions.md §2 (topocentric N-E-U, left-handed, V a
// zenith angle, azimuth A = Hz + omega). Formulas cite docs/geodesy.md ("Corrected algorithm").
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "plumb/model/observation.hpp"
#include "plumb/result.hpp"

namespace plumb::model {

// A topocentric or platform vector (N, E, U) in metres. The triple is left-handed
// (N x E = -U, conventions §2); rotation matrices act on it as plain matrices.
using Vec3 = std::array<double, 3>;
// A 3x3 matrix, row-major: m[row][col].
using Mat3 = std::array<Vec3, 3>;

// Why a geometric computation cannot give an answer. Every degenerate input has its own value;
// no function of the geometry part returns NaN instead of one of these.
enum class GeometryErrc : std::uint16_t {
  invalid_argument = 1,   // a caller-side value is unusable (empty prism id, zero trials, ...)
  non_finite_value,       // NaN or infinity in an observation, coordinate or layout
  non_positive_distance,  // slope distance <= 0
  angle_out_of_range,     // Hz or V outside [0, 360) deg
  invalid_precision,      // instrument sigma negative, non-finite, or all zero where needed
  too_few_prisms,         // fewer than three (distinct, usable) prisms
  missing_prism,          // P1, P2 or P3 absent (paper method)
  unknown_prism,          // an observed prism the method cannot place (not in the layout, or
                          // a fourth prism for the three-prism method)
  duplicate_prism,        // the same prism id twice where ids must be unique (layout, points)
  inconsistent_repeats,   // repeated/two-face observations of one prism disagree too much
  coincident_prisms,      // two prisms at the same place
  collinear_prisms,       // the prisms lie on one line: roll about it is undetermined
  spacing_too_small,      // prisms too close for a meaningful answer (see SolveOptions)
  wrong_side,             // P3 on the -E_PT side / platform normal pointing down (relabel P2/P3)
  no_convergence,         // the least-squares iteration did not converge
};

const char* to_string(GeometryErrc e) noexcept;

using GeometryError = BasicError<GeometryErrc>;
template <class T>
using GeoResult = Result<T, GeometryError>;

// A prism of a platform layout: coordinates in the platform frame PT (conventions §3:
// origin P1, +N_PT towards P2, U_PT normal to the prism plane, P3 at E_PT > 0), metres.
struct LayoutPoint {
  std::string prism;
  Vec3 p_m{};
};

// An observation reduced to face I and averaged over its repeats (conventions §2).
struct ReducedObservation {
  std::string prism;
  double hz_deg = 0.0;                 // face-I horizontal direction, [0, 360)
  double v_deg = 0.0;                  // face-I zenith angle, [0, 180]
  double s_m = 0.0;                    // slope distance
  int n_face1 = 0;                     // how many face-I observations were averaged
  int n_face2 = 0;                     // how many face-II observations were averaged
  std::optional<std::int64_t> utc_ns;  // mean time of the averaged observations that had one
  double hz_spread_deg = 0.0;          // max - min of the averaged face-I Hz values (0 for one)
  double v_spread_deg = 0.0;
  double s_spread_m = 0.0;

  [[nodiscard]] int count() const noexcept { return n_face1 + n_face2; }
};

// Tolerances for averaging repeats. Face I and face II of one target differ by twice the
// collimation / index error (a few arcsec on a calibrated instrument); a larger spread means a
// wrong target or a mislabelled prism.
struct ReductionOptions {
  double max_angle_spread_deg = 0.02;  // 72 arcsec, Hz and V alike
  double max_distance_spread_m = 0.01;
};

// Converts an angle written in `unit` to degrees (gon: 400 = 360 deg; dms: DDD.MMSS via
// units::dms_to_deg — validating MM/SS < 60 is the text parser's job).
double angle_to_deg(double value, AngleUnit unit);

// Checks every observation (finite, s > 0, Hz and V in [0, 360) deg), reduces face II to face I
// (Hz_I = Hz_II + 180 mod 360, V_I = 360 - V_II; conventions §2) and averages the repeats of
// each prism (Hz as a circular mean, so 359.999 and 0.001 average to 0). Prisms keep the order
// of their first appearance.
GeoResult<std::vector<ReducedObservation>> reduce_observations(
    std::span<const Observation> observations, const ReductionOptions& options = {});

// Polar to topocentric, docs/geodesy.md eq. 3 (corrected, erratum 3): with A = Hz + omega,
// x = s (sin z cos A, sin z sin A, cos z). omega_deg = 0 leaves N along the circle zero.
Vec3 polar_to_neu(double hz_deg, double v_deg, double s_m, double omega_deg);

// The inverse of eq. 3 (paper eq. 3, right-hand part): the face-I or face-II observation of a
// point x (N, E, U) relative to the instrument. Used by the simulator and the tests.
enum class Face { one, two };
Observation neu_to_polar(const Vec3& x_m, double omega_deg, Face face, std::string prism = {});

}  // namespace plumb::model
