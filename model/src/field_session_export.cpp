// SPDX-License-Identifier: Apache-2.0
// What a field-session table hands on (field_session.hpp): the gate failures not
// overridden, the calibration sessions for the estimator and the `calib solve` CSV.
#include <algorithm>
#include <string>

#include "field_session_internal.hpp"

namespace plumb::model {

using fs::fmt_fixed;

std::vector<GateFailure> failed_gates(const FieldSessionTable& table,
                                      std::span<const std::string> overridden) {
  auto is_over = [&](std::string_view f) {
    return std::find(overridden.begin(), overridden.end(), f) != overridden.end();
  };
  std::vector<GateFailure> out;
  for (const auto& r : table.positions)
    for (const auto& n : r.flags) {
      const char* name = to_string(n.flag);
      if (is_over(name)) continue;
      out.push_back({r.index, name, "position " + r.id + ": " + name + ": " + n.message});
    }
  if (!table.spread.ok && !is_over("tilt_spread_too_small"))
    out.push_back({std::nullopt, "tilt_spread_too_small",
                   "session: tilt_spread_too_small: " + table.spread.message});
  return out;
}

std::vector<CalibrationSession> to_calibration_sessions(const FieldSessionTable& table) {
  std::vector<CalibrationSession> out;
  for (const auto& r : table.positions) {
    if (!r.usable()) continue;
    CalibrationSession s;
    s.id = r.id;
    s.measured_pitch_deg = r.measured_pitch_deg;
    s.measured_roll_deg = r.measured_roll_deg;
    s.geodetic_pitch_deg = r.geodetic_pitch_deg;
    s.geodetic_roll_deg = r.geodetic_roll_deg;
    s.measured_pitch_std_deg = r.measured_pitch_std_deg;
    s.measured_roll_std_deg = r.measured_roll_std_deg;
    s.geodetic_pitch_sigma_deg = r.geodetic_pitch_sigma_deg;
    s.geodetic_roll_sigma_deg = r.geodetic_roll_sigma_deg;
    s.temperature_c = r.temperature_c;
    out.push_back(std::move(s));
  }
  return out;
}

std::string to_solve_csv(const FieldSessionTable& table) {
  bool temps = false;
  for (const auto& r : table.positions)
    if (r.usable()) temps = true;
  for (const auto& r : table.positions)
    if (r.usable() && !r.temperature_c) temps = false;
  std::string out =
      "session,measured_pitch_deg,measured_roll_deg,geodetic_pitch_deg,geodetic_roll_deg,"
      "geodetic_pitch_sigma_deg,geodetic_roll_sigma_deg,measured_pitch_std_deg,"
      "measured_roll_std_deg";
  out += temps ? ",temperature_c\n" : "\n";
  auto num = [](double v) { return fmt_fixed(v, 9); };
  for (const auto& r : table.positions) {
    if (!r.usable()) continue;
    out += r.id + "," + num(r.measured_pitch_deg) + "," + num(r.measured_roll_deg) + "," +
           num(r.geodetic_pitch_deg) + "," + num(r.geodetic_roll_deg) + "," +
           num(r.geodetic_pitch_sigma_deg) + "," + num(r.geodetic_roll_sigma_deg) + "," +
           num(r.measured_pitch_std_deg) + "," + num(r.measured_roll_std_deg);
    if (temps) out += "," + fmt_fixed(*r.temperature_c, 4);
    out += "\n";
  }
  return out;
}

}  // namespace plumb::model
