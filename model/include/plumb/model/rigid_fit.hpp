// SPDX-License-Identifier: Apache-2.0
// Weighted least-squares rigid-body fit of a known platform layout to three or more prisms.
//
// Model (docs/geodesy.md "Corrected algorithm", last paragraph; paper eq. 1 with erratum 4):
//   x_i = t + R(alpha, beta, gamma) p_i + e_i,   e_i ~ N(0, C_i),
// with p_i the layout (platform frame), x_i the eq. 3 points and C_i their covariance from the
// instrument precision (precision.hpp). Started from Horn/Kabsch (SVD, det = +1), then
// Gauss-Newton on (alpha, beta, gamma, t) minimising sum e_i^T C_i^-1 e_i.
//
// Why a layout check: the paper's eq. 9 "control" recomputes S13 and theta from the same
// observations and is therefore an identity (docs/geodesy.md erratum 10). The real check compares
// the measured prism-to-prism distances with the independently known layout.
#pragma once

#include <optional>
#include <span>
#include <string>
#include <vector>

#include "plumb/model/attitude.hpp"
#include "plumb/model/geometry.hpp"
#include "plumb/model/observation.hpp"
#include "plumb/model/precision.hpp"

namespace plumb::model {

struct FitOptions {
  int max_iterations = 50;
  double step_tol_rad = 1e-12;     // converged when every angle step is below this
  double coincident_tol_m = 1e-4;  // layout or measured points closer than this
  double min_spacing_m = 0.01;     // the layout's (and the measurement's) extent at least this
  double collinear_tol = 1e-3;     // second singular value / first of the centred points
  double check_k_sigma = 3.0;      // layout distance check: |measured - layout| <= k sigma
  // Reject (spacing_too_small) when the a-priori 1-sigma of pitch or roll exceeds this: the
  // prisms are too close for the distance. <= 0 disables the check.
  double max_sigma_deg = 1.0;
};

// Measured - fitted, per prism.
struct PrismResidual {
  std::string prism;
  Vec3 residual_m{};  // (N, E, U)
  double norm_m = 0.0;
  double normalised = 0.0;  // sqrt(e^T C^-1 e): ~ chi with 3 degrees of freedom
};

// One measured prism-to-prism distance against the layout.
struct DistanceCheck {
  std::string from;
  std::string to;
  double measured_m = 0.0;
  double layout_m = 0.0;
  double diff_m = 0.0;   // measured - layout
  double sigma_m = 0.0;  // 1-sigma of the measured distance (from C_from + C_to)
  bool ok = true;        // |diff| <= check_k_sigma * sigma
};

struct RigidFit {
  Attitude attitude;
  Vec3 translation_m{};  // t: the layout origin in the topocentric frame
  std::vector<PrismResidual> residuals;
  int redundancy = 0;   // 3 n - 6
  double sigma0 = 0.0;  // a-posteriori unit-weight sigma, sqrt(e^T W e / redundancy)
  // A-priori 1-sigma and covariance of alpha, beta, gamma, (J^T W J)^-1; multiply by sigma0^2
  // for the a-posteriori covariance.
  AttitudeSigma sigma;
  std::vector<DistanceCheck> layout_check;
  bool layout_ok = true;  // every distance check passed
  int iterations = 0;
};

// Validates a layout: at least three prisms, unique ids, finite coordinates, not coincident,
// not collinear, extent >= min_spacing_m, and (when it names P1, P2, P3) P3 on the +E_PT side.
GeoResult<bool> validate_layout(std::span<const LayoutPoint> layout,
                                const FitOptions& options = {});

// The fit. Every observed prism must be in the layout (unknown_prism); at least three must be
// observed. Without omega the attitude is unoriented (alpha from the circle zero).
GeoResult<RigidFit> fit_rigid(std::span<const ReducedObservation> observations,
                              std::span<const LayoutPoint> layout, std::optional<double> omega_deg,
                              const InstrumentPrecision& precision = {},
                              const FitOptions& options = {});

}  // namespace plumb::model
