// SPDX-License-Identifier: Apache-2.0
// Inclinometer calibration estimator: additive (paper) and mounting (offsets + yaw) models.
//
// Input: N calibration sessions, each a pair (inclinometer reading averaged over the
// session, geodetic attitude of the platform from the total station), both in the paper's
// pitch/roll convention (docs/conventions.md §3-§4: beta > 0 when the +N_PT end is lower,
// gamma > 0 when the +E_PT end is higher; a nominally aligned sensor reads
// sin X = -sin(beta), sin Y = cos(beta) sin(gamma)).
//
// Every correction is a value ADDED to a reading (conventions.md §6, docs/geodesy.md errata 13);
// differences are geodetic - measured.
//
// ---- The two models (this is the definition conventions.md cites) ----------------------
//
// Additive model (the paper's, Table 1): per axis, in the pitch/roll convention,
//     beta_true  = beta_measured  + k_beta,
//     gamma_true = gamma_measured + k_gamma,
// k = mean of (geodetic - measured) over the sessions that pass the outlier screen.
//
// Mounting model (docs/geodesy.md "Applying a calibration", conventions.md §6), in axis-tilt
// (sine) space: with s = (sin X, sin Y) the measured axis-tilt sines of the sensor and
// t = (sin X_P, sin Y_P) those of the platform axes N_PT, E_PT,
//     t = R2(psi) (s + k),   R2(psi) = [[cos psi, -sin psi], [sin psi, cos psi]],
// psi = yaw of the sensor axes relative to the platform axes: the angle from N_PT to x_S,
// positive CLOCKWISE seen from above (conventions.md §5); k = (k_x, k_y) the zero offsets,
// stated as angles: the sine-space offset is sin(k_x_deg), sin(k_y_deg). docs/geodesy.md's c is
// -k. For a session the sines come from the CSV's pitch/roll exactly:
//     s = (-sin beta_m, cos beta_m sin gamma_m),   t = (-sin beta_g, cos beta_g sin gamma_g).
// The same model read in the pitch/roll plane (X = -beta is a reflection of the x axis, so
// the rotation sense flips), to first order in the small angles:
//     [beta_g, gamma_g] ~= R2(-psi) [beta_m + k_beta, gamma_m + k_gamma],
//     k_beta = -k_x,  k_gamma = +k_y,
// i.e. beta_g ~= beta_m + k_beta + psi gamma_m and gamma_g ~= gamma_m + k_gamma - psi beta_m
// (psi in radians). The offsets reported as offset_pitch_deg / offset_roll_deg are k_beta and
// k_gamma so defined; offset_x_deg / offset_y_deg are k_x and k_y. psi = 0 gives the additive
// model (in sine space; it differs from the paper's angle-space means by < 0.2 % of k for
// tilts below 3 deg).
//
// ---- Estimation rules --------------------------------------------------------------------
//
// Outliers (both models, stated rule): with n >= min_sessions_for_screening, a value is an
// outlier when its robust z-score |r - median(r)| / (1.4826 MAD(r)) exceeds mad_factor
// (default 5; 1.4826 makes the MAD a consistent sigma for normal data). Additive: r is the
// difference, screened per axis. Mounting: r is the residual of a first fit on all sessions;
// a session outlying on either axis is left out and the model refitted once. When sigmas are
// given, r is first divided by its session's sigma (heteroscedastic data). Why 5 and not
// 3: on clean normal synthetic data with 10 sessions (calib_synthetic_test's setup, 2000
// seeds) a 3-sigma screen of the mounting residuals flagged a session in 36 % of the
// calibrations and, by trimming good data, made the stated standard errors 13 % too small
// (coverage of 1.96 SE: 0.89); at 5 it flags 6.5 % and coverage is 0.925. The screen is
// therefore a gross-error (blunder) check. Outliers are excluded from the statistics,
// listed in the result, and named in the recommendation; nothing is dropped silently.
//
// Mounting fit: Gauss-Newton least squares on (psi, k_x, k_y) in sine space, weighted by
// 1 / (sigma_geodetic^2 + sigma_measured^2) per axis when sigma columns are given (the
// measured std is taken as the uncertainty of the session's mean reading, conservatively,
// because readings within a session are autocorrelated), otherwise unweighted. Standard
// errors: sqrt(diag((J^T W J)^-1) * s0^2), s0^2 = weighted RSS / (2N - 3) (a posteriori
// variance factor, so mis-scaled sigmas act only as relative weights).
//
// Yaw F-test: the additive model is the mounting model with psi = 0 (nested, one parameter
// fewer), fitted to the same sessions with the same weights:
//     F = (RSS_0 - RSS_1) / (RSS_1 / (2N - 3)),  p = 1 - F_cdf(F; 1, 2N - 3);
// psi is significant when p < significance_level (default 0.05).
//
// Yaw estimability (stated rule): psi is determined only by how the measured tilt changes
// from session to session. Let C be the 2x2 covariance of the measured (pitch, roll) points
// about their centroid and spread_min_deg = sqrt(lambda_min(C)) their spread in the
// least-spread direction. psi is estimable when N >= 3 and
//     spread_min_deg > yaw_spread_factor * noise_deg  (default factor 3) and > 1e-6 deg,
// noise_deg being the unweighted RMS residual of the mounting fit (dof-corrected). When all
// sessions share one tilt (or one tilt direction, spread along a single line where a yaw
// cannot be told apart from cross-axis coupling) psi is reported as not estimable, yaw
// fields are absent, and the offsets are those of the psi = 0 fit.
#pragma once

#include <cstddef>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "plumb/result.hpp"

namespace plumb::model {

// One calibration session in the pitch/roll convention (degrees). Sigmas are 1-sigma;
// absent means "not given" (then the fit is unweighted).
struct CalibrationSession {
  std::string id;                   // session label from the input, e.g. "1"
  double measured_pitch_deg = 0.0;  // beta_m from the mapped sensor X, Y (conv. §4)
  double measured_roll_deg = 0.0;   // gamma_m
  double geodetic_pitch_deg = 0.0;  // beta_g (total station, docs/geodesy.md)
  double geodetic_roll_deg = 0.0;   // gamma_g
  std::optional<double> measured_pitch_std_deg;
  std::optional<double> measured_roll_std_deg;
  std::optional<double> geodetic_pitch_sigma_deg;
  std::optional<double> geodetic_roll_sigma_deg;
  // Mean sensor temperature during the session (deg C), for the temperature coefficients.
  std::optional<double> temperature_c;
};

struct EstimatorOptions {
  double mad_factor = 5.0;                     // outlier rule: robust |z| above this
  std::size_t min_sessions_for_screening = 5;  // fewer sessions: no screening (said so)
  double significance_level = 0.05;            // yaw F-test
  double yaw_spread_factor = 3.0;              // estimability: spread_min > factor * noise
  // Temperature coefficients are estimated only when the sessions' temperatures span at
  // least this (deg C); docs/calibration.md §8.
  double min_temp_span_c = 5.0;
};

// Per-axis statistics of geodetic - measured (additive model), outliers excluded.
struct AxisStats {
  double mean_deg = 0.0;              // the correction to ADD to readings
  double std_deg = 0.0;               // sample (n-1) standard deviation
  double se_deg = 0.0;                // std / sqrt(n)
  std::size_t n = 0;                  // sessions used
  double mean_all_deg = 0.0;          // mean over every session, outliers included
  std::vector<std::size_t> outliers;  // indices into the input sessions
};

struct AdditiveFit {
  AxisStats pitch;
  AxisStats roll;
  bool screened = false;  // false when n < min_sessions_for_screening
  // Correlation of the pitch differences with the measured roll (and roll differences with
  // the measured pitch): a yaw shows up as these (docs/geodesy.md, Table 1: r = -0.72).
  double r_dpitch_roll = 0.0;
  double r_droll_pitch = 0.0;
};

struct MountingFit {
  bool yaw_estimable = false;
  std::string yaw_not_estimable_reason;  // empty when estimable
  std::optional<double> yaw_deg;         // psi, sensor relative to platform, clockwise
  std::optional<double> yaw_se_deg;
  std::optional<double> yaw_p_value;  // F-test against psi = 0
  std::optional<double> f_statistic;
  bool yaw_significant = false;
  double offset_pitch_deg = 0.0;  // k_beta (= -k_x), added to pitch
  double offset_roll_deg = 0.0;   // k_gamma (= k_y), added to roll
  double offset_pitch_se_deg = 0.0;
  double offset_roll_se_deg = 0.0;
  double offset_x_deg = 0.0;  // k_x, axis-tilt form (conventions.md §6)
  double offset_y_deg = 0.0;  // k_y
  double sigma0 = 0.0;        // a posteriori std of unit weight
  double noise_deg = 0.0;     // unweighted RMS residual (dof-corrected)
  int dof = 0;                // 2N - 3 (or 2N - 2 when psi is not fitted)
  bool weighted = false;
  double spread_min_deg = 0.0;        // tilt spread, least-spread direction
  double spread_max_deg = 0.0;        // tilt spread, most-spread direction
  std::vector<std::size_t> outliers;  // indices into the input sessions
  bool screened = false;
};

// Residuals (geodetic - model prediction) of one session, in the pitch/roll convention.
struct SessionResidual {
  std::string id;
  double diff_pitch_deg = 0.0;  // geodetic - measured
  double diff_roll_deg = 0.0;
  double additive_pitch_deg = 0.0;  // diff - additive mean
  double additive_roll_deg = 0.0;
  double mounting_pitch_deg = 0.0;  // geodetic - mounting-model prediction
  double mounting_roll_deg = 0.0;
  bool additive_pitch_outlier = false;
  bool additive_roll_outlier = false;
  bool mounting_outlier = false;
};

enum class CalibrationModelKind { additive, mounting };
constexpr const char* to_string(CalibrationModelKind k) noexcept {
  return k == CalibrationModelKind::additive ? "additive" : "mounting";
}

// Temperature coefficients of the zero offsets (docs/calibration.md §8), in the form the
// daemon applies before the calibration: X' = X - temp_coeff_x (T - temp_ref_c), Y' likewise.
// Fitted jointly with the recommended model's offsets (and yaw when it is estimable), in sine
// space, on the sessions the mounting fit kept:
//     t = R2(psi) (s - c (T - T_ref) + k),
// with T_ref the mean temperature of those sessions. Significance: nested-model F-test of this
// fit against the same model without c (2 parameters fewer, same sessions and weights):
//     F = ((RSS_0 - RSS_1) / 2) / (RSS_1 / (2N - p)),  p-value = 1 - F_cdf(F; 2, 2N - p),
// p = 5 with the yaw, 4 without. Not estimated (and said why) when a session has no
// temperature, the span is below min_temp_span_c, fewer than 2N - p = 2 degrees of freedom
// remain, or the temperature is collinear with the tilt.
struct TemperatureFit {
  bool estimated = false;
  std::string not_estimated_reason;   // empty when estimated
  std::optional<double> temp_ref_c;   // mean temperature of the sessions used
  std::optional<double> temp_span_c;  // max - min
  std::optional<double> coeff_x_deg_per_c;
  std::optional<double> coeff_y_deg_per_c;
  std::optional<double> coeff_x_se_deg_per_c;
  std::optional<double> coeff_y_se_deg_per_c;
  std::optional<double> f_statistic;
  std::optional<double> p_value;
  bool significant = false;  // p < significance_level
  int dof = 0;
  bool with_yaw = false;  // fitted together with the yaw
};

struct CalibrationReport {
  AdditiveFit additive;
  MountingFit mounting;
  TemperatureFit temperature;
  std::vector<SessionResidual> residuals;  // one per input session, input order
  CalibrationModelKind recommended = CalibrationModelKind::additive;
  std::string recommendation;  // for a technician: what to do and why
};

// Fits both models. Errors: invalid_argument for fewer than 2 sessions, non-finite values,
// a negative sigma or a zero total variance; the sigma columns must be given for every
// session or for none.
Result<CalibrationReport> estimate_calibration(std::span<const CalibrationSession> sessions,
                                               const EstimatorOptions& options = {});

// Regularised incomplete beta function I_x(a, b), a, b > 0, 0 <= x <= 1 (continued
// fraction, Numerical Recipes 3rd ed. §6.4; Abramowitz & Stegun 26.5.8). NaN outside.
double regularized_incomplete_beta(double a, double b, double x) noexcept;

// CDF of Fisher's F distribution with d1, d2 degrees of freedom (A&S 26.6.2):
// P(F <= x) = I_{d1 x / (d1 x + d2)}(d1/2, d2/2).
double f_distribution_cdf(double x, double d1, double d2) noexcept;

// Upper tail P(F > x) = I_{d2 / (d2 + d1 x)}(d2/2, d1/2), accurate for small p-values.
double f_distribution_sf(double x, double d1, double d2) noexcept;

}  // namespace plumb::model
