// SPDX-License-Identifier: Apache-2.0
// Applying a calibration to live readings: raw device axes -> corrected tower tilt.
//
// Chain (docs/geodesy.md "Applying a calibration to live readings", docs/conventions.md §4-§6):
//  1. Axis mapping (conventions.md §4): sensor X = sign_x * device[src_x], Y = sign_y *
//     device[src_y], each of X/Y one of +-device_x, +-device_y (configuration, never code).
//  1b. Temperature compensation of the zero offsets (conventions.md §6, "Temperature"), when
//     configured: X' = X - c_x (T - T_ref), Y' = Y - c_y (T - T_ref), in degrees, on the
//     mapped sensor axes, before the calibration. c > 0: the axis reads higher when warmer.
//     A reading without a temperature is corrected without it and says so
//     (TowerTilt::temperature_missing).
//  2. Up vector in the sensor frame u_S (conventions.md §4):
//       asin type: u_S = (sin X, sin Y, sqrt(1 - sin^2 X - sin^2 Y));
//       atan type: u_S = (tan X, tan Y, 1) / |(tan X, tan Y, 1)|.
//  3. Calibration -> up vector u_P in the platform frame (N_PT, E_PT, U_PT):
//       additive (the paper's, calibration.hpp): measured pitch/roll from u_S
//         (sin beta_m = -u_x, cos beta_m sin gamma_m = u_y, cos beta_m cos gamma_m = u_z),
//         beta = beta_m + k_beta, gamma = gamma_m + k_gamma (corrections ADDED, §6),
//         u_P = (-sin beta, cos beta sin gamma, cos beta cos gamma) (third row of eq. 1's R);
//       mounting (calibration.hpp, conventions.md §6):
//         (u_P,x, u_P,y) = R2(psi) ((u_x, u_y) + (sin k_x, sin k_y)), u_P,z = sqrt(1 - ...).
//  4. Platform -> tower (conventions.md §6: "the tower's tilt is the platform's plus a
//     surveyed bracket-to-tower offset"): with psi_TP the yaw of N_PT from x_T (clockwise;
//     nominal from the installation, plus the surveyed yaw correction when known) and b the
//     surveyed bracket tilt offset (axis-tilt form in the PLATFORM axes N_PT/E_PT, added like
//     k: the tilt the platform shows when the tower axis is truly vertical, negated):
//         (u_T,x, u_T,y) = R2(psi_TP) ((u_P,x, u_P,y) + (sin b_x, sin b_y)).
//     With no surveyed offset b = 0 and every result carries bracket_offset_known = false,
//     which outputs print as "bracket_offset: unknown".
//  5. Outputs (conventions.md §5): X_T = asin(u_T,x), Y_T = asin(u_T,y), tilt tau = acos(u_T,z)
//     (computed as atan2(|u_T,h|, u_T,z), the same angle without acos's loss near 0),
//     slope t_T = -(u_T,x, u_T,y) / u_T,z, lean direction atan2(t_T,y, t_T,x) from x_T
//     clockwise, lean azimuth A_T + direction, t_NE = R2(A_T) t_T.
//
// The daemon builds one ApplyPlan per sensor at start-up (validation, sin/cos of every
// constant angle) and calls ApplyPlan::apply() per reading: noexcept, no allocation.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "plumb/model/calibration.hpp"
#include "plumb/result.hpp"

namespace plumb::model {

// How the sensor reports an axis angle (conventions.md §4).
enum class SensorType : std::uint8_t { asin_type, atan_type };

enum class DeviceAxis : std::uint8_t { x, y };

// One sensor axis taken from a device axis with a sign: X = sign * device[source].
struct AxisSource {
  DeviceAxis source = DeviceAxis::x;
  bool negate = false;
};

struct AxisMapping {
  AxisSource x{DeviceAxis::x, false};
  AxisSource y{DeviceAxis::y, false};
};

// A platform calibration (calibration.hpp defines the two models and their signs).
struct SensorCalibration {
  std::string id;  // calibration id named by each corrected sample
  CalibrationModelKind model = CalibrationModelKind::additive;
  double pitch_correction_deg = 0.0;  // additive: k_beta, added to pitch
  double roll_correction_deg = 0.0;   // additive: k_gamma, added to roll
  double yaw_deg = 0.0;               // mounting: psi, sensor from platform, clockwise
  double offset_x_deg = 0.0;          // mounting: k_x (axis-tilt form, = -k_beta)
  double offset_y_deg = 0.0;          // mounting: k_y (= k_gamma)
};

// The calibration a report recommends (or the one asked for). The mounting model needs an
// estimable yaw; asking for it otherwise is an error (not_estimable).
Result<SensorCalibration> calibration_from_report(const CalibrationReport& report,
                                                  CalibrationModelKind model, std::string id);

// Surveyed bracket-to-tower offset of the platform (axis-tilt form, added) and a correction
// to the nominal platform yaw.
struct BracketOffset {
  double tilt_x_deg = 0.0;
  double tilt_y_deg = 0.0;
  double yaw_correction_deg = 0.0;
};

// Per-sensor temperature coefficients of the zero offsets (conventions.md §6, "Temperature"):
// the drift of the mapped sensor axes X, Y per degree Celsius above temp_ref_c.
struct TemperatureCompensation {
  double coeff_x_deg_per_c = 0.0;  // c_x: dX/dT of the zero offset
  double coeff_y_deg_per_c = 0.0;  // c_y
  double ref_c = 20.0;             // T_ref: the temperature at which the correction is zero
};

// X' = X - c (T - T_ref) for one axis (conventions.md §6, "Temperature").
constexpr double compensate_temperature(double axis_deg, double coeff_deg_per_c,
                                        double temperature_c, double ref_c) noexcept {
  return axis_deg - coeff_deg_per_c * (temperature_c - ref_c);
}

struct SensorSetup {
  SensorType type = SensorType::asin_type;
  AxisMapping mapping;
  std::optional<TemperatureCompensation> temperature;  // absent: no compensation
  SensorCalibration calibration;
  double platform_yaw_deg = 0.0;         // nominal yaw of N_PT from x_T, clockwise
  std::optional<BracketOffset> bracket;  // absent: "bracket_offset: unknown"
  double tower_x_azimuth_deg = 0.0;      // A_T, azimuth of x_T clockwise from north
};

enum class ApplyStatus : std::uint8_t {
  ok,
  invalid_input,  // a non-finite reading
  out_of_range,   // no up vector: |u_h| >= 1 (e.g. sin^2 X + sin^2 Y >= 1), or |axis| >= 90
};

// One corrected reading (conventions.md §7 names).
struct TowerTilt {
  ApplyStatus status = ApplyStatus::ok;
  bool bracket_offset_known = false;
  // Temperature compensation is configured but the reading had no temperature: corrected
  // without it (the pipeline flags the sample kQualityNoTemperature).
  bool temperature_missing = false;
  double sx_deg = 0.0;  // sensor X after mapping and temperature compensation
  double sy_deg = 0.0;  // sensor Y after mapping and temperature compensation
  double xt_deg = 0.0;  // tower-frame axis tilts (+ end up)
  double yt_deg = 0.0;
  double tilt_deg = 0.0;            // tau
  double lean_direction_deg = 0.0;  // from x_T, clockwise, [0, 360)
  double lean_azimuth_deg = 0.0;    // from north, clockwise, [0, 360)
  double slope_xt = 0.0;            // t_T, metres of displacement per metre of height
  double slope_yt = 0.0;
  double slope_n = 0.0;  // t_NE = R2(A_T) t_T
  double slope_e = 0.0;
};

// Precomputed per-sensor constants; cheap to copy.
class ApplyPlan {
 public:
  // Validates the setup (X and Y from different device axes, finite angles, offsets below
  // 45 deg) and precomputes sin/cos of every constant angle.
  static Result<ApplyPlan> make(const SensorSetup& setup);

  // Raw device axes (device-native degrees, before mapping) and the reading's temperature
  // (nullopt: the device reported none) -> corrected tower tilt.
  TowerTilt apply(double device_x_deg, double device_y_deg,
                  std::optional<double> temperature_c) const noexcept;

  bool temperature_compensated() const noexcept { return temp_; }

  bool bracket_offset_known() const noexcept { return bracket_known_; }
  // The calibration id each corrected sample must name (conventions.md §6).
  const std::string& calibration_id() const noexcept { return calibration_id_; }

 private:
  ApplyPlan() = default;
  SensorType type_ = SensorType::asin_type;
  bool x_from_y_ = false, y_from_y_ = true;
  double x_sign_ = 1.0, y_sign_ = 1.0;
  bool temp_ = false;
  double tcx_ = 0.0, tcy_ = 0.0, tref_c_ = 0.0;
  bool mounting_ = false;
  // additive: cos/sin of k_beta, k_gamma
  double ckb_ = 1.0, skb_ = 0.0, ckg_ = 1.0, skg_ = 0.0;
  // mounting: R2(psi) and sine-space offsets
  double cpsi_ = 1.0, spsi_ = 0.0, kx_ = 0.0, ky_ = 0.0;
  // platform -> tower: R2(psi_TP), bracket offsets; tower azimuth A_T
  double ctp_ = 1.0, stp_ = 0.0, bx_ = 0.0, by_ = 0.0;
  double cat_ = 1.0, sat_ = 0.0, at_deg_ = 0.0;
  bool bracket_known_ = false;
  std::string calibration_id_;
};

}  // namespace plumb::model
