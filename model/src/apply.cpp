// SPDX-License-Identifier: Apache-2.0
// Applying a calibration to one reading: the formulas of apply.hpp (docs/geodesy.md "Applying a
// calibration to live readings", docs/conventions.md §4-§6), with constants precomputed.
#include "plumb/model/apply.hpp"

#include <cmath>

#include "plumb/units.hpp"

namespace plumb::model {
namespace {

using units::deg_to_rad;
using units::rad_to_deg;

constexpr double kMaxConstantDeg = 45.0;  // larger offsets/corrections are config errors
constexpr double kMaxTempCoeffDegPerC = 0.1;

bool finite_small(double v_deg) {
  return std::isfinite(v_deg) && std::fabs(v_deg) < kMaxConstantDeg;
}

// [0, 360) without the branchy general wrap: the inputs here lie in (-540, 540).
inline double wrap360(double deg) noexcept {
  if (deg < 0.0) deg += 360.0;
  if (deg >= 360.0) deg -= 360.0;
  return deg;
}

}  // namespace

Result<SensorCalibration> calibration_from_report(const CalibrationReport& report,
                                                  CalibrationModelKind model, std::string id) {
  SensorCalibration c;
  c.id = std::move(id);
  c.model = model;
  if (model == CalibrationModelKind::additive) {
    c.pitch_correction_deg = report.additive.pitch.mean_deg;
    c.roll_correction_deg = report.additive.roll.mean_deg;
    return c;
  }
  const MountingFit& m = report.mounting;
  if (!m.yaw_estimable || !m.yaw_deg)
    return fail(Errc::not_estimable,
                "mounting model: the yaw is not estimable from these "
                "sessions (" +
                    m.yaw_not_estimable_reason + ")");
  c.yaw_deg = *m.yaw_deg;
  c.offset_x_deg = m.offset_x_deg;
  c.offset_y_deg = m.offset_y_deg;
  return c;
}

Result<ApplyPlan> ApplyPlan::make(const SensorSetup& s) {
  if (s.mapping.x.source == s.mapping.y.source)
    return fail(Errc::invalid_argument,
                "axis mapping: sensor X and Y must come from different device axes");
  const SensorCalibration& c = s.calibration;
  for (double v :
       {c.pitch_correction_deg, c.roll_correction_deg, c.yaw_deg, c.offset_x_deg, c.offset_y_deg})
    if (!finite_small(v))
      return fail(Errc::invalid_argument, "calibration '" + c.id +
                                              "': corrections, offsets and yaw must be "
                                              "finite and below 45 deg");
  if (!std::isfinite(s.platform_yaw_deg) || !std::isfinite(s.tower_x_azimuth_deg))
    return fail(Errc::invalid_argument, "platform yaw and tower azimuth must be finite");
  if (s.bracket && (!finite_small(s.bracket->tilt_x_deg) || !finite_small(s.bracket->tilt_y_deg) ||
                    !finite_small(s.bracket->yaw_correction_deg)))
    return fail(Errc::invalid_argument, "bracket offset must be finite and below 45 deg");

  if (s.temperature) {
    const TemperatureCompensation& t = *s.temperature;
    // A MEMS zero drifts by thousandths of a degree per degree Celsius; 0.1 deg/C is a unit
    // error, not a sensor (the configuration loader has the same limits).
    if (!std::isfinite(t.coeff_x_deg_per_c) || !std::isfinite(t.coeff_y_deg_per_c) ||
        std::fabs(t.coeff_x_deg_per_c) > kMaxTempCoeffDegPerC ||
        std::fabs(t.coeff_y_deg_per_c) > kMaxTempCoeffDegPerC || !std::isfinite(t.ref_c))
      return fail(Errc::invalid_argument,
                  "temperature coefficients must be finite and at most 0.1 deg/C, the "
                  "reference temperature finite");
  }

  ApplyPlan p;
  p.type_ = s.type;
  if (s.temperature) {
    p.temp_ = true;
    p.tcx_ = s.temperature->coeff_x_deg_per_c;
    p.tcy_ = s.temperature->coeff_y_deg_per_c;
    p.tref_c_ = s.temperature->ref_c;
  }
  p.calibration_id_ = c.id;
  p.x_from_y_ = s.mapping.x.source == DeviceAxis::y;
  p.y_from_y_ = s.mapping.y.source == DeviceAxis::y;
  p.x_sign_ = s.mapping.x.negate ? -1.0 : 1.0;
  p.y_sign_ = s.mapping.y.negate ? -1.0 : 1.0;
  p.mounting_ = c.model == CalibrationModelKind::mounting;
  p.ckb_ = std::cos(deg_to_rad(c.pitch_correction_deg));
  p.skb_ = std::sin(deg_to_rad(c.pitch_correction_deg));
  p.ckg_ = std::cos(deg_to_rad(c.roll_correction_deg));
  p.skg_ = std::sin(deg_to_rad(c.roll_correction_deg));
  p.cpsi_ = std::cos(deg_to_rad(c.yaw_deg));
  p.spsi_ = std::sin(deg_to_rad(c.yaw_deg));
  p.kx_ = std::sin(deg_to_rad(c.offset_x_deg));  // sine-space offset (calibration.hpp)
  p.ky_ = std::sin(deg_to_rad(c.offset_y_deg));
  double yaw_tp_deg = s.platform_yaw_deg;
  if (s.bracket) {
    p.bracket_known_ = true;
    yaw_tp_deg += s.bracket->yaw_correction_deg;
    p.bx_ = std::sin(deg_to_rad(s.bracket->tilt_x_deg));
    p.by_ = std::sin(deg_to_rad(s.bracket->tilt_y_deg));
  }
  p.ctp_ = std::cos(deg_to_rad(yaw_tp_deg));
  p.stp_ = std::sin(deg_to_rad(yaw_tp_deg));
  p.at_deg_ = units::wrap_360_deg(s.tower_x_azimuth_deg);
  p.cat_ = std::cos(deg_to_rad(p.at_deg_));
  p.sat_ = std::sin(deg_to_rad(p.at_deg_));
  return p;
}

TowerTilt ApplyPlan::apply(double device_x_deg, double device_y_deg,
                           std::optional<double> temperature_c) const noexcept {
  TowerTilt out;
  out.bracket_offset_known = bracket_known_;
  // 1. Axis mapping (conventions.md §4).
  out.sx_deg = x_sign_ * (x_from_y_ ? device_y_deg : device_x_deg);
  out.sy_deg = y_sign_ * (y_from_y_ ? device_y_deg : device_x_deg);
  // 1b. Temperature compensation of the zero offsets (conventions.md §6, "Temperature").
  if (temp_) {
    if (temperature_c && std::isfinite(*temperature_c)) {
      out.sx_deg = compensate_temperature(out.sx_deg, tcx_, *temperature_c, tref_c_);
      out.sy_deg = compensate_temperature(out.sy_deg, tcy_, *temperature_c, tref_c_);
    } else {
      out.temperature_missing = true;
    }
  }
  if (!std::isfinite(out.sx_deg) || !std::isfinite(out.sy_deg)) {
    out.status = ApplyStatus::invalid_input;
    return out;
  }
  if (std::fabs(out.sx_deg) >= 90.0 || std::fabs(out.sy_deg) >= 90.0) {
    out.status = ApplyStatus::out_of_range;
    return out;
  }
  const double xr = deg_to_rad(out.sx_deg), yr = deg_to_rad(out.sy_deg);

  // 2. Up vector in the sensor frame (conventions.md §4).
  double ux = 0, uy = 0, uz = 0;
  if (type_ == SensorType::asin_type) {
    ux = std::sin(xr);
    uy = std::sin(yr);
    const double h2 = ux * ux + uy * uy;
    if (!(h2 < 1.0)) {
      out.status = ApplyStatus::out_of_range;
      return out;
    }
    uz = std::sqrt(1.0 - h2);
  } else {
    const double tx = std::tan(xr), ty = std::tan(yr);
    const double inv = 1.0 / std::sqrt(tx * tx + ty * ty + 1.0);
    ux = tx * inv;
    uy = ty * inv;
    uz = inv;
  }

  // 3. Calibration: sensor -> platform (calibration.hpp, conventions.md §6).
  double px = 0, py = 0;
  if (!mounting_) {
    // sin(beta_m) = -u_x; cos(beta_m) >= 0 since |beta_m| < 90 deg.
    const double sbm = -ux;
    const double cbm = std::sqrt(1.0 - ux * ux);
    const double sgm = uy / cbm, cgm = uz / cbm;  // u_y = cb sg, u_z = cb cg
    // beta = beta_m + k_beta, gamma = gamma_m + k_gamma (angle addition formulas).
    const double sb = sbm * ckb_ + cbm * skb_;
    const double cb = cbm * ckb_ - sbm * skb_;
    const double sg = sgm * ckg_ + cgm * skg_;
    px = -sb;
    py = cb * sg;
  } else {
    const double ax = ux + kx_, ay = uy + ky_;
    px = cpsi_ * ax - spsi_ * ay;  // R2(psi), conventions.md §5
    py = spsi_ * ax + cpsi_ * ay;
  }

  // 4. Platform -> tower: R2(psi_TP) (u_P,h + b).
  const double bxp = px + bx_, byp = py + by_;
  const double tx_u = ctp_ * bxp - stp_ * byp;
  const double ty_u = stp_ * bxp + ctp_ * byp;
  const double h2 = tx_u * tx_u + ty_u * ty_u;
  if (!(h2 < 1.0)) {
    out.status = ApplyStatus::out_of_range;
    return out;
  }
  const double uzt = std::sqrt(1.0 - h2);

  // 5. Outputs (conventions.md §5).
  out.xt_deg = rad_to_deg(std::asin(tx_u));
  out.yt_deg = rad_to_deg(std::asin(ty_u));
  out.tilt_deg = rad_to_deg(std::atan2(std::sqrt(h2), uzt));
  out.slope_xt = -tx_u / uzt;
  out.slope_yt = -ty_u / uzt;
  out.lean_direction_deg = wrap360(rad_to_deg(std::atan2(out.slope_yt, out.slope_xt)));
  out.lean_azimuth_deg = wrap360(at_deg_ + out.lean_direction_deg);
  out.slope_n = cat_ * out.slope_xt - sat_ * out.slope_yt;  // R2(A_T) t_T
  out.slope_e = sat_ * out.slope_xt + cat_ * out.slope_yt;
  return out;
}

}  // namespace plumb::model
