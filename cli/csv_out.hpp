// SPDX-License-Identifier: Apache-2.0
// plumbctl's CSV output (--csv): RFC 4180 quoting, and the rows of the daemon's JSON replies
// that several commands print (issue 13 "Output and export"). Times are RFC 3339 UTC with
// milliseconds, plus utc_ns where the protocol has it (docs/conventions.md §7, §8).
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

namespace plumbctl {

// One CSV field: quoted when it holds a comma, quote, CR or LF ("" for a quote inside).
std::string csv_field(std::string_view text);
// A JSON value as a CSV field: numbers as JSON prints them, strings quoted as needed, null
// and absent values empty.
std::string csv_value(const nlohmann::ordered_json& v);
// obj[key] as csv_value, "" when obj is not an object or has no such key.
std::string csv_of(const nlohmann::ordered_json& obj, const char* key);
// A line of fields joined by commas, with '\n'.
std::string csv_line(const std::vector<std::string>& fields);

// The header and one row of a sample (latest, export: docs/protocol.md "sample"): the
// columns of docs/conventions.md §7.
std::string sample_csv_header();
std::string sample_csv_row(const nlohmann::ordered_json& sample);

// A history point's calibration: "3", "2+3" when it mixes calibrations, "" for none.
std::string point_calibration(const nlohmann::ordered_json& point);

}  // namespace plumbctl
