// SPDX-License-Identifier: Apache-2.0
// Precision of the attitude: per-point covariance, first-order propagation and Monte Carlo.
//
// docs/geodesy.md "Precision (first order, level sights)". The instrument's 1-sigma errors are
// sigma_Hz = sigma_V = angle_arcsec and sigma_s = dist_mm + dist_ppm * s (InstrumentPrecision);
// an observation averaged from n readings (faces, repeats) gets sigma / sqrt(n) — random,
// independent errors; systematic instrument errors are not modelled.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>

#include "plumb/model/attitude.hpp"
#include "plumb/model/geometry.hpp"
#include "plumb/model/observation.hpp"

namespace plumb::model {

// The 1-sigma errors of one reduced observation (radians for angles, metres for s).
struct ObservationSigma {
  double hz_rad = 0.0;
  double v_rad = 0.0;
  double s_m = 0.0;
};
ObservationSigma observation_sigma(const ReducedObservation& obs, const InstrumentPrecision& p);

// Checks that a precision is usable: finite, non-negative, not all zero.
GeoResult<bool> validate_precision(const InstrumentPrecision& p);

// 3x3 covariance (m^2) of the eq. 3 point of one observation: J diag(sHz^2, sV^2, ss^2) J^T,
// J = d(N, E, U) / d(Hz, V, s).
Mat3 point_covariance_m2(const ReducedObservation& obs, const InstrumentPrecision& p,
                         double omega_deg);

// 1-sigma of (alpha, beta, gamma) and their covariance.
struct AttitudeSigma {
  double alpha_deg = 0.0;
  double beta_deg = 0.0;
  double gamma_deg = 0.0;
  Mat3 covariance_deg2{};  // order alpha, beta, gamma
};

// First-order propagation through the paper method: the Jacobian of (alpha, beta, gamma) with
// respect to every Hz, V and s by central differences (steps 1e-4 deg, 1e-4 m; verified
// against Monte Carlo and the level-sight formulas in tests/model/geometry_precision_test.cpp).
GeoResult<AttitudeSigma> propagate_first_order(std::span<const ReducedObservation> observations,
                                               std::optional<double> omega_deg,
                                               const InstrumentPrecision& precision = {},
                                               const SolveOptions& options = {});

// Seeded Monte Carlo of the paper method: `trials` noisy copies of the observations
// (Gaussian errors with the sigmas above, std::mt19937_64(seed)), re-solved; sample (n-1)
// standard deviations about the sample mean (reported, so a bias shows). Trials that fail
// (degenerate after noise) are counted, not used.
struct MonteCarloResult {
  AttitudeSigma sigma;
  Attitude mean;  // sample means (alpha as a circular mean about the noise-free alpha)
  std::size_t trials = 0;
  std::size_t failures = 0;
};
GeoResult<MonteCarloResult> monte_carlo(std::span<const ReducedObservation> observations,
                                        std::optional<double> omega_deg,
                                        const InstrumentPrecision& precision, std::size_t trials,
                                        std::uint64_t seed, const SolveOptions& options = {});

// docs/geodesy.md's closed forms (level-sight approximation) for the three-prism geometry:
// sigma_Ui^2 = (D_i sigma_z)^2 + (cos z_i sigma_s)^2,
// sigma_beta = sqrt(sU1^2 + sU2^2) / S12,
// sigma_gamma = sqrt(sU3^2 + k^2 sU2^2 + (1-k)^2 sU1^2) / e3, k = S13 cos(theta)/S12,
// e3 = S13 sin(theta). D_i is the horizontal distance s sin z.
struct LevelSightSigma {
  double beta_deg = 0.0;
  double gamma_deg = 0.0;
};
LevelSightSigma level_sight_sigma(const ReducedObservation& p1, const ReducedObservation& p2,
                                  const ReducedObservation& p3, const InstrumentPrecision& p);

}  // namespace plumb::model
