// SPDX-License-Identifier: Apache-2.0
// plumbctl calib solve's report: the estimate of both models as JSON, as a table for people
// and as CSV (solve_report.hpp; the keys calib.apply reads back are in
// plumb/protocol/calibration_document.hpp).
#include "calib/solve_report.hpp"

#include <fmt/format.h>

#include <cmath>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "plumb/protocol/calibration_document.hpp"

namespace plumbctl {
namespace {

namespace pm = plumb::model;
using json = nlohmann::ordered_json;
namespace sr = plumb::protocol::solve_report;

json ids_json(const std::vector<pm::CalibrationSession>& s, const std::vector<std::size_t>& idx) {
  json a = json::array();
  for (std::size_t i : idx) a.push_back(s[i].id);
  return a;
}

json axis_json(const pm::AxisStats& a, const std::vector<pm::CalibrationSession>& s) {
  return {{sr::kMeanDeg, a.mean_deg},
          {"std_deg", a.std_deg},
          {sr::kSeDeg, a.se_deg},
          {"n", a.n},
          {"outliers", ids_json(s, a.outliers)},
          {"n_outliers", a.outliers.size()},
          {"mean_all_deg", a.mean_all_deg}};
}

json opt_json(const std::optional<double>& v) { return v ? json(*v) : json(nullptr); }

// The temperature block (calibration.hpp TemperatureFit; docs/calibration.md §8).
json temperature_json(const pm::TemperatureFit& t, const pm::EstimatorOptions& o) {
  return {{"estimated", t.estimated},
          {"not_estimated_reason", t.not_estimated_reason},
          {"temp_ref_c", opt_json(t.temp_ref_c)},
          {"temp_span_c", opt_json(t.temp_span_c)},
          {"min_temp_span_c", o.min_temp_span_c},
          {"temp_coeff_x_deg_per_c", opt_json(t.coeff_x_deg_per_c)},
          {"temp_coeff_y_deg_per_c", opt_json(t.coeff_y_deg_per_c)},
          {"temp_coeff_x_se_deg_per_c", opt_json(t.coeff_x_se_deg_per_c)},
          {"temp_coeff_y_se_deg_per_c", opt_json(t.coeff_y_se_deg_per_c)},
          {"f_statistic", opt_json(t.f_statistic)},
          {"p_value", opt_json(t.p_value)},
          {"significant", t.significant},
          {"dof", t.dof},
          {"with_yaw", t.with_yaw},
          {"applied_as", "X' = X - temp_coeff_x_deg_per_c (T - temp_ref_c), Y' likewise"}};
}

std::string wrap(const std::string& text, std::size_t width, const std::string& indent) {
  std::string out, line;
  std::size_t pos = 0;
  while (pos < text.size()) {
    std::size_t end = text.find(' ', pos);
    if (end == std::string::npos) end = text.size();
    const std::string word = text.substr(pos, end - pos);
    if (!line.empty() && line.size() + 1 + word.size() > width) {
      out += indent + line + "\n";
      line.clear();
    }
    line += (line.empty() ? "" : " ") + word;
    pos = end + 1;
  }
  if (!line.empty()) out += indent + line + "\n";
  return out;
}

std::string ids_text(const std::vector<pm::CalibrationSession>& s,
                     const std::vector<std::size_t>& idx) {
  if (idx.empty()) return "-";
  std::string out;
  for (std::size_t i : idx) out += (out.empty() ? "" : ",") + s[i].id;
  return out;
}

}  // namespace

json report_json(const std::string& file, const std::vector<pm::CalibrationSession>& s,
                 const pm::CalibrationReport& r, const pm::EstimatorOptions& o) {
  const auto& m = r.mounting;
  json res = json::array();
  for (const auto& x : r.residuals)
    res.push_back({{"session", x.id},
                   {"diff_pitch_deg", x.diff_pitch_deg},
                   {"diff_roll_deg", x.diff_roll_deg},
                   {"additive_residual_pitch_deg", x.additive_pitch_deg},
                   {"additive_residual_roll_deg", x.additive_roll_deg},
                   {"mounting_residual_pitch_deg", x.mounting_pitch_deg},
                   {"mounting_residual_roll_deg", x.mounting_roll_deg},
                   {"additive_pitch_outlier", x.additive_pitch_outlier},
                   {"additive_roll_outlier", x.additive_roll_outlier},
                   {"mounting_outlier", x.mounting_outlier}});
  return {{"file", file},
          {"sessions", s.size()},
          {"conventions",
           "pitch/roll = beta/gamma of docs/conventions.md §3; corrections and offsets are ADDED "
           "to readings; yaw = sensor axes from platform axes, clockwise seen from above; model "
           "definitions in model/include/plumb/model/calibration.hpp"},
          {sr::kAdditive,
           {{sr::kPitch, axis_json(r.additive.pitch, s)},
            {sr::kRoll, axis_json(r.additive.roll, s)},
            {"screened", r.additive.screened},
            {"outlier_rule", fmt::format("|d - median| > {} x 1.4826 x MAD", o.mad_factor)},
            {"r_dpitch_measured_roll", r.additive.r_dpitch_roll},
            {"r_droll_measured_pitch", r.additive.r_droll_pitch}}},
          {sr::kMounting,
           {{sr::kYawEstimable, m.yaw_estimable},
            {"yaw_not_estimable_reason", m.yaw_not_estimable_reason},
            {sr::kYawDeg, opt_json(m.yaw_deg)},
            {sr::kYawSeDeg, opt_json(m.yaw_se_deg)},
            {"yaw_p_value", opt_json(m.yaw_p_value)},
            {"yaw_significant", m.yaw_significant},
            {"f_statistic", opt_json(m.f_statistic)},
            {"significance_level", o.significance_level},
            {"offset_pitch_deg", m.offset_pitch_deg},
            {"offset_roll_deg", m.offset_roll_deg},
            {sr::kOffsetPitchSeDeg, m.offset_pitch_se_deg},
            {sr::kOffsetRollSeDeg, m.offset_roll_se_deg},
            {sr::kOffsetXDeg, m.offset_x_deg},
            {sr::kOffsetYDeg, m.offset_y_deg},
            {"dof", m.dof},
            {"weighted", m.weighted},
            {"sigma0", m.sigma0},
            {"noise_deg", m.noise_deg},
            {"tilt_spread_min_deg", m.spread_min_deg},
            {"tilt_spread_max_deg", m.spread_max_deg},
            {"outliers", ids_json(s, m.outliers)}}},
          {"temperature", temperature_json(r.temperature, o)},
          {"residuals", res},
          {sr::kRecommended, pm::to_string(r.recommended)},
          {"recommendation", r.recommendation}};
}

// Wraps text at `width` columns with an indent, for the recommendation paragraph.

void print_table(const std::string& file, const std::vector<pm::CalibrationSession>& s,
                 const pm::CalibrationReport& r, const pm::EstimatorOptions& o) {
  const auto& a = r.additive;
  const auto& m = r.mounting;
  fmt::print("{}: {} sessions ({}; pitch/roll = beta/gamma, docs/conventions.md §3)\n\n", file,
             s.size(), m.weighted ? "weighted by the sigma columns" : "unweighted");
  fmt::print("Additive model (the paper's): correction ADDED to readings\n");
  fmt::print("  {:<6} {:>11} {:>10} {:>10} {:>4}  {}\n", "axis", "mean [deg]", "std [deg]",
             "se [deg]", "n", "outliers");
  for (const auto* ax : {&a.pitch, &a.roll})
    fmt::print("  {:<6} {:>+11.4f} {:>10.4f} {:>10.4f} {:>4}  {}\n",
               ax == &a.pitch ? "pitch" : "roll", ax->mean_deg, ax->std_deg, ax->se_deg, ax->n,
               ids_text(s, ax->outliers));
  fmt::print("  outlier screen: {}\n",
             a.screened ? fmt::format("|d - median| > {} x 1.4826 x MAD", o.mad_factor)
                        : std::string("not applied (too few sessions)"));
  fmt::print("  correlation of pitch differences with measured roll: r = {:+.2f}\n\n",
             a.r_dpitch_roll);

  fmt::print(
      "Mounting model: offsets ADDED, yaw of the sensor axes from the platform axes "
      "(clockwise +)\n");
  if (m.yaw_estimable) {
    fmt::print("  yaw           {:>+9.3f} deg  +/- {:.3f}   F = {:.3f} ({}, {}), p = {:.4f}: {}\n",
               *m.yaw_deg, *m.yaw_se_deg, *m.f_statistic, 1, m.dof, *m.yaw_p_value,
               m.yaw_significant ? "significant" : "not significant");
  } else {
    fmt::print("  yaw           not estimable: {}\n", m.yaw_not_estimable_reason);
  }
  fmt::print("  offset pitch  {:>+9.4f} deg  +/- {:.4f}\n", m.offset_pitch_deg,
             m.offset_pitch_se_deg);
  fmt::print("  offset roll   {:>+9.4f} deg  +/- {:.4f}\n", m.offset_roll_deg,
             m.offset_roll_se_deg);
  fmt::print(
      "  residual noise {:.4f} deg per axis; tilt spread {:.3f} / {:.3f} deg; outliers {}\n\n",
      m.noise_deg, m.spread_min_deg, m.spread_max_deg, ids_text(s, m.outliers));

  const auto& tf = r.temperature;
  fmt::print("Temperature coefficients (X' = X - c_x (T - T_ref), Y' likewise)\n");
  if (tf.estimated) {
    fmt::print("  T_ref {:.2f} deg C, span {:.2f} deg C{}\n", *tf.temp_ref_c, *tf.temp_span_c,
               tf.with_yaw ? ", fitted with the yaw" : "");
    fmt::print("  c_x {:>+10.6f} deg/C +/- {:.6f}   c_y {:>+10.6f} deg/C +/- {:.6f}\n",
               *tf.coeff_x_deg_per_c, *tf.coeff_x_se_deg_per_c, *tf.coeff_y_deg_per_c,
               *tf.coeff_y_se_deg_per_c);
    fmt::print("  F = {:.3f} (2, {}), p = {:.4f}: {}\n\n", *tf.f_statistic, tf.dof, *tf.p_value,
               tf.significant ? "significant" : "not significant");
  } else {
    fmt::print("  not estimated: {}\n\n", tf.not_estimated_reason);
  }

  fmt::print("Residuals [deg]: difference = geodetic - measured; residual = geodetic - model\n");
  fmt::print("  {:<8} {:>9} {:>9} {:>10} {:>10} {:>10} {:>10}  {}\n", "session", "d_pitch",
             "d_roll", "add_pitch", "add_roll", "mnt_pitch", "mnt_roll", "flags");
  for (const auto& x : r.residuals) {
    std::string flags;
    if (x.additive_pitch_outlier) flags += "pitch-outlier ";
    if (x.additive_roll_outlier) flags += "roll-outlier ";
    if (x.mounting_outlier) flags += "mounting-outlier";
    fmt::print("  {:<8} {:>+9.4f} {:>+9.4f} {:>+10.4f} {:>+10.4f} {:>+10.4f} {:>+10.4f}  {}\n",
               x.id, x.diff_pitch_deg, x.diff_roll_deg, x.additive_pitch_deg, x.additive_roll_deg,
               x.mounting_pitch_deg, x.mounting_roll_deg, flags);
  }
  fmt::print("\nRecommended: {}\n{}", pm::to_string(r.recommended),
             wrap(r.recommendation, 88, "  "));
}

void print_csv(const std::vector<pm::CalibrationSession>& s, const pm::CalibrationReport& r) {
  const auto& a = r.additive;
  const auto& m = r.mounting;
  // Summary as '#' comment lines (plumbctl's CSV reader skips them), then the residual table.
  fmt::print(
      "# additive: pitch_mean_deg={:.6f} pitch_std_deg={:.6f} pitch_se_deg={:.6f} "
      "pitch_n={} roll_mean_deg={:.6f} roll_std_deg={:.6f} roll_se_deg={:.6f} roll_n={}\n",
      a.pitch.mean_deg, a.pitch.std_deg, a.pitch.se_deg, a.pitch.n, a.roll.mean_deg, a.roll.std_deg,
      a.roll.se_deg, a.roll.n);
  if (m.yaw_estimable)
    fmt::print("# mounting: yaw_deg={:.6f} yaw_se_deg={:.6f} yaw_p_value={:.6g} ", *m.yaw_deg,
               *m.yaw_se_deg, *m.yaw_p_value);
  else
    fmt::print("# mounting: yaw not estimable ");
  fmt::print("offset_pitch_deg={:.6f} offset_roll_deg={:.6f}\n", m.offset_pitch_deg,
             m.offset_roll_deg);
  const auto& tf = r.temperature;
  if (tf.estimated)
    fmt::print(
        "# temperature: temp_ref_c={:.3f} temp_coeff_x_deg_per_c={:.7f} "
        "temp_coeff_y_deg_per_c={:.7f} p_value={:.6g} significant={}\n",
        *tf.temp_ref_c, *tf.coeff_x_deg_per_c, *tf.coeff_y_deg_per_c, *tf.p_value,
        tf.significant ? 1 : 0);
  else
    fmt::print("# temperature: not estimated: {}\n", tf.not_estimated_reason);
  fmt::print("# recommended: {}\n", pm::to_string(r.recommended));
  fmt::print(
      "session,diff_pitch_deg,diff_roll_deg,additive_residual_pitch_deg,"
      "additive_residual_roll_deg,mounting_residual_pitch_deg,mounting_residual_roll_deg,"
      "additive_pitch_outlier,additive_roll_outlier,mounting_outlier\n");
  (void)s;
  for (const auto& x : r.residuals)
    fmt::print("{},{:.6f},{:.6f},{:.6f},{:.6f},{:.6f},{:.6f},{},{},{}\n", x.id, x.diff_pitch_deg,
               x.diff_roll_deg, x.additive_pitch_deg, x.additive_roll_deg, x.mounting_pitch_deg,
               x.mounting_roll_deg, x.additive_pitch_outlier ? 1 : 0,
               x.additive_roll_outlier ? 1 : 0, x.mounting_outlier ? 1 : 0);
}

}  // namespace plumbctl
