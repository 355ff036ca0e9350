// SPDX-License-Identifier: Apache-2.0
// The calibration document of calib.apply (docs/protocol.md "calib.apply") and the names of
// the stored calibration parameters, for every part of plumb that writes or reads them:
// plumbctl calib solve --json writes the document, plumbd's calib.apply reads it into a
// storage::Calibration, plumbd's pipeline reads the stored parameters back (model
// definitions: model/include/plumb/model/apply.hpp SensorCalibration, docs/calibration.md).
#pragma once

#include <string>
#include <string_view>

#include "plumb/protocol/request.hpp"
#include "plumb/result.hpp"
#include "plumb/storage/types.hpp"

namespace plumb::protocol {

// Calibration models (storage::Calibration::model, calib.apply "model").
inline constexpr std::string_view kModelAdditive = "additive";
inline constexpr std::string_view kModelMounting = "mounting";

// Stored parameter names (storage::CalibrationParameter::name; the unit is in the name).
// additive: k_beta and k_gamma, added to pitch and roll.
inline constexpr std::string_view kParamPitchCorrectionDeg = "pitch_correction_deg";
inline constexpr std::string_view kParamRollCorrectionDeg = "roll_correction_deg";
// mounting: psi (sensor axes from platform axes, clockwise) and the offsets k_x, k_y.
inline constexpr std::string_view kParamYawDeg = "yaw_deg";
inline constexpr std::string_view kParamOffsetXDeg = "offset_x_deg";
inline constexpr std::string_view kParamOffsetYDeg = "offset_y_deg";

// The keys of `plumbctl calib solve --json` that calib.apply reads (the report has more).
namespace solve_report {
inline constexpr const char* kRecommended = "recommended";
inline constexpr const char* kAdditive = "additive";  // {"pitch": AXIS, "roll": AXIS}
inline constexpr const char* kPitch = "pitch";
inline constexpr const char* kRoll = "roll";
inline constexpr const char* kMeanDeg = "mean_deg";  // of an AXIS: the correction
inline constexpr const char* kSeDeg = "se_deg";      // of an AXIS: its standard error
inline constexpr const char* kMounting = "mounting";
inline constexpr const char* kYawEstimable = "yaw_estimable";
inline constexpr const char* kYawDeg = "yaw_deg";
inline constexpr const char* kYawSeDeg = "yaw_se_deg";
inline constexpr const char* kOffsetXDeg = "offset_x_deg";
inline constexpr const char* kOffsetYDeg = "offset_y_deg";
inline constexpr const char* kOffsetPitchSeDeg = "offset_pitch_se_deg";  // se of offset_x_deg
inline constexpr const char* kOffsetRollSeDeg = "offset_roll_se_deg";    // se of offset_y_deg
}  // namespace solve_report

// A calibration document -> the calibration to store, for one sensor. Accepted documents:
//  - the output of `plumbctl calib solve --json` (model: its "recommended" unless `model`
//    names one; the mounting model needs "yaw_estimable": true);
//  - an exported calibration: an object with "model" and "parameters" (a list of
//    {name, value, std_error} or an object name -> value), as calib.show and the storage
//    export "<db>.calibrations.json" write them; a whole export file is accepted when it
//    holds exactly one calibration for the sensor (the last one).
// document_json is JSON text; model is "", "additive" or "mounting".
Result<storage::Calibration, ProtocolError> calibration_from_document(
    std::string_view document_json, const std::string& sensor_id, const std::string& model);

}  // namespace plumb::protocol
