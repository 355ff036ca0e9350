// SPDX-License-Identifier: Apache-2.0
// A stored calibration row read back, by the readers and the calibration export alike:
// its parameters_json (docs/storage.md §2: [{"name", "value", "std_error"}, ...]) and the
// row of kCalibrationColumns.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "plumb/storage/sqlite.hpp"
#include "plumb/storage/types.hpp"

namespace plumb::storage::detail {

// The parameters of `text`. The writer stores only well-formed lists; a row damaged or added
// by hand gives the entries that are objects with a string name and numeric values (a missing
// value or std_error reads 0), never an exception in a reader.
inline std::vector<CalibrationParameter> parse_calibration_parameters(const std::string& text) {
  std::vector<CalibrationParameter> out;
  const auto params = nlohmann::json::parse(text, nullptr, false);
  if (!params.is_array()) return out;
  for (const auto& p : params) {
    if (!p.is_object()) continue;
    const auto name = p.find("name");
    const auto value = p.find("value");
    const auto std_error = p.find("std_error");
    if (name == p.end() || !name->is_string()) continue;
    if ((value != p.end() && !value->is_number()) ||
        (std_error != p.end() && !std_error->is_number()))
      continue;
    out.push_back({name->get<std::string>(), value == p.end() ? 0.0 : value->get<double>(),
                   std_error == p.end() ? 0.0 : std_error->get<double>()});
  }
  return out;
}

// The columns decode_calibration_row reads, in its order (calibrations c JOIN sensors s).
inline constexpr const char* kCalibrationColumns =
    "c.id, s.name, c.model, c.parameters_json, c.provenance_json, c.applied_by, "
    "c.applied_utc_ns";

inline Calibration decode_calibration_row(const Stmt& row) {
  Calibration c;
  c.id = row.col_int(0);
  c.sensor_id = row.col_text(1);
  c.model = row.col_text(2);
  c.parameters = parse_calibration_parameters(row.col_text(3));
  c.provenance_json = row.col_text(4);
  c.applied_by = row.col_text(5);
  c.applied_utc_ns = row.col_int(6);
  return c;
}

}  // namespace plumb::storage::detail
