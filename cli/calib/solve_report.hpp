// SPDX-License-Identifier: Apache-2.0
// plumbctl calib solve's report of a calibration estimate (model/include/plumb/model/
// calibration.hpp): JSON (the document calib.apply reads), a table for people, or CSV.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "plumb/model/calibration.hpp"

namespace plumbctl {

// The report as JSON; `file`: where the sessions came from.
nlohmann::ordered_json report_json(const std::string& file,
                                   const std::vector<plumb::model::CalibrationSession>& s,
                                   const plumb::model::CalibrationReport& r,
                                   const plumb::model::EstimatorOptions& o);
// The report as a table on stdout.
void print_table(const std::string& file, const std::vector<plumb::model::CalibrationSession>& s,
                 const plumb::model::CalibrationReport& r, const plumb::model::EstimatorOptions& o);
// The summary as '#' lines, then the residual table as CSV, on stdout.
void print_csv(const std::vector<plumb::model::CalibrationSession>& s,
               const plumb::model::CalibrationReport& r);

}  // namespace plumbctl
