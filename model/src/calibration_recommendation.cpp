// SPDX-License-Identifier: Apache-2.0
// The calibration report's recommendation in English (calibration.hpp,
// CalibrationReport::recommendation): which model to configure and with what values, which
// sessions were left out, and what to survey next; and the number formats it uses.
#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>

#include "calibration_internal.hpp"
#include "plumb/units.hpp"

namespace plumb::model::calib {
namespace {

std::string join_ids(std::span<const CalibrationSession> sessions,
                     const std::vector<std::size_t>& idx) {
  std::string out;
  for (std::size_t i : idx) {
    if (!out.empty()) out += ", ";
    out += sessions[i].id;
  }
  return out;
}

}  // namespace

std::string fmt_fixed(double v, int decimals) {
  std::array<char, 64> buf{};
  auto res =
      std::to_chars(buf.data(), buf.data() + buf.size(), v, std::chars_format::fixed, decimals);
  return std::string(buf.data(), res.ptr);
}
std::string fmt_signed(double v, int decimals) {
  std::string s = fmt_fixed(v, decimals);
  return v >= 0 ? "+" + s : s;
}
std::string fmt_p(double p) {
  if (p < 1e-4) return "< 0.0001";
  return fmt_fixed(p, 4);
}

std::string recommendation_text(std::span<const CalibrationSession> sessions,
                                const CalibrationReport& rep, const EstimatorOptions& opt,
                                double typical_tilt_deg) {
  using units::deg_to_rad;
  const MountingFit& m = rep.mounting;
  std::string text;
  const auto& ap = rep.additive.pitch;
  const auto& ar = rep.additive.roll;
  const std::string add_corr = "add " + fmt_signed(ap.mean_deg, 4) + " deg to pitch and " +
                               fmt_signed(ar.mean_deg, 4) + " deg to roll";
  if (rep.recommended == CalibrationModelKind::mounting) {
    text = "Use the MOUNTING model. The sensor axes are turned " + fmt_signed(*m.yaw_deg, 2) +
           " deg (+/- " + fmt_fixed(*m.yaw_se_deg, 2) +
           ", clockwise positive) relative to the platform axes; this yaw is significant (F-test " +
           "p = " + fmt_p(*m.yaw_p_value) + "). An additive correction cannot represent it: at " +
           "this calibration's mean tilt of " + fmt_fixed(typical_tilt_deg, 2) +
           " deg it shifts the cross axis by " +
           fmt_fixed(std::fabs(deg_to_rad(*m.yaw_deg)) * typical_tilt_deg, 4) +
           " deg, and the error grows with the tilt. Configure yaw " + fmt_signed(*m.yaw_deg, 3) +
           " deg with offsets pitch " + fmt_signed(m.offset_pitch_deg, 4) + " deg, roll " +
           fmt_signed(m.offset_roll_deg, 4) + " deg.";
  } else {
    text = "Use the ADDITIVE model: " + add_corr + " readings (standard errors " +
           fmt_fixed(ap.se_deg, 4) + " and " + fmt_fixed(ar.se_deg, 4) + " deg).";
    if (!m.yaw_estimable) {
      text += " The sensor yaw could not be checked: " + m.yaw_not_estimable_reason +
              ". To check it, survey sessions with the platform tilted in at least two " +
              "different directions, by at least " +
              fmt_fixed(std::max(0.1, 10.0 * m.noise_deg), 2) + " deg.";
    } else {
      text += " The fitted sensor yaw " + fmt_signed(*m.yaw_deg, 2) + " deg (+/- " +
              fmt_fixed(*m.yaw_se_deg, 2) +
              ") is not significant (F-test p = " + fmt_p(*m.yaw_p_value) +
              " >= " + fmt_fixed(opt.significance_level, 2) + "), so the simpler model is enough.";
    }
  }
  for (const auto* ax : {&ap, &ar}) {
    if (ax->outliers.empty()) continue;
    text += std::string(" Sessions ") + join_ids(sessions, ax->outliers) +
            " were left out of the " + (ax == &ap ? "pitch" : "roll") +
            " mean as outliers (more than " + fmt_fixed(opt.mad_factor, 0) +
            " robust sigma, 1.4826 MAD, from the median difference): re-check their survey and " +
            "readings.";
  }
  if (!m.outliers.empty())
    text += " Sessions " + join_ids(sessions, m.outliers) +
            " were left out of the mounting fit as outliers (residual more than " +
            fmt_fixed(opt.mad_factor, 0) + " robust sigma from the median).";
  const TemperatureFit& tf = rep.temperature;
  if (tf.estimated && tf.significant)
    text += " The zero offsets drift with temperature (F-test p = " + fmt_p(*tf.p_value) +
            "): configure temp_coeff_x_deg_per_c = " + fmt_signed(*tf.coeff_x_deg_per_c, 5) +
            ", temp_coeff_y_deg_per_c = " + fmt_signed(*tf.coeff_y_deg_per_c, 5) +
            ", temp_ref_c = " + fmt_fixed(*tf.temp_ref_c, 1) + ".";
  else if (tf.estimated)
    text += " No significant temperature drift (F-test p = " + fmt_p(*tf.p_value) + ").";
  else if (tf.temp_span_c)
    text += " Temperature coefficients not estimated: " + tf.not_estimated_reason + ".";
  if (!rep.additive.screened)
    text += " With fewer than " + std::to_string(opt.min_sessions_for_screening) +
            " sessions no outlier screening was possible; survey more sessions.";
  return text;
}

}  // namespace plumb::model::calib
