// SPDX-License-Identifier: Apache-2.0
// The pieces of the calibration estimator (calibration.cpp, estimate_calibration), each in
// its own file: robust statistics (calibration_statistics.cpp), the mounting-model least
// squares (mounting_fit.cpp), the temperature fit (temperature_fit.cpp) and the English
// recommendation (calibration_recommendation.cpp). Private to plumb::model.
#pragma once

#include <Eigen/Dense>
#include <cstddef>
#include <span>
#include <string>
#include <vector>

#include "plumb/model/calibration.hpp"

namespace plumb::model::calib {

// MAD to sigma for normally distributed data (1 / Phi^-1(3/4)).
inline constexpr double kMadToSigma = 1.4826;
// Below this spread (deg) sessions count as identical whatever the noise.
inline constexpr double kMinSpreadDeg = 1e-6;

// ---- calibration_recommendation.cpp: numbers in words ----

// v with `decimals` decimals; the same with a sign always; a p-value ("< 0.0001" when tiny).
std::string fmt_fixed(double v, int decimals);
std::string fmt_signed(double v, int decimals);
std::string fmt_p(double p);

// The recommendation a technician can act on (CalibrationReport::recommendation), from the
// finished report; typical_tilt_deg is the kept sessions' mean tilt (the mounting model's
// cross-axis error grows with it).
std::string recommendation_text(std::span<const CalibrationSession> sessions,
                                const CalibrationReport& rep, const EstimatorOptions& opt,
                                double typical_tilt_deg);

// ---- calibration_statistics.cpp: robust statistics of one series ----

// Robust outlier flags on one series: |r - med| > factor * 1.4826 * MAD (calibration.hpp).
std::vector<bool> robust_outliers(const std::vector<double>& r, double factor);
// Pearson correlation of a and b (0 when either is constant).
double correlation(const std::vector<double>& a, const std::vector<double>& b);
// Mean, spread and standard error of d without the flagged outliers.
AxisStats axis_stats(const std::vector<double>& d, const std::vector<bool>& outlier);

// ---- mounting_fit.cpp: the mounting model t = R2(psi)(s + k) ----

// Axis-tilt sines of a pitch/roll pair (conventions.md §4): (-sin b, cos b sin g).
Eigen::Vector2d axis_sines(double beta_deg, double gamma_deg);
// Inverse of axis_sines: pitch/roll (deg) of axis-tilt sines.
void pitch_roll_of(const Eigen::Vector2d& t, double* beta_deg, double* gamma_deg);
// The 2-D rotation by psi (conventions.md §5).
Eigen::Matrix2d r2(double psi_rad);

struct Prepared {
  std::vector<Eigen::Vector2d> s, t;  // measured / geodetic axis sines
  std::vector<Eigen::Vector2d> w;     // weights per axis (1/rad^2), or 1
  bool weighted = false;
};

// Result of one least-squares fit of t = R2(psi)(s + k) over a subset of sessions.
struct Fit {
  double psi_rad = 0.0;
  Eigen::Vector2d k = Eigen::Vector2d::Zero();
  Eigen::Matrix3d q = Eigen::Matrix3d::Zero();  // (J^T W J)^-1 (psi row/col zero if fixed)
  double rss_w = 0.0;                           // weighted RSS (sine units)
  int dof = 0;
  bool ok = false;
};

// Checks the sessions and turns them into axis sines and weights.
Result<Prepared> prepare(std::span<const CalibrationSession> sessions);
// The least-squares fit over the sessions idx, psi fitted or fixed at 0.
Fit fit_model(const Prepared& p, const std::vector<std::size_t>& idx, bool with_psi);
// Pitch/roll residuals (deg) of session i under a fit: geodetic - prediction.
Eigen::Vector2d residual_deg(const CalibrationSession& s, const Prepared& p, std::size_t i,
                             const Fit& f);
// Residuals in units of their stated sigma when sigmas are given (so that a session with a
// long sight and a large sigma is not mistaken for an outlier), unchanged otherwise.
std::vector<double> standardised(std::vector<double> r, const Prepared& p, int axis);

// ---- temperature_fit.cpp ----

// Joint fit of t = R2(psi) (s - c dT + k) by Gauss-Newton (psi optional), weighted as the
// mounting fit; see TemperatureFit in calibration.hpp.
TemperatureFit fit_temperature(std::span<const CalibrationSession> sessions, const Prepared& p,
                               const std::vector<std::size_t>& idx, const Fit& base, bool with_psi,
                               const EstimatorOptions& opt);

}  // namespace plumb::model::calib
