// SPDX-License-Identifier: Apache-2.0
// Samples as the replies carry them (sample_json.hpp).
#include "sample_json.hpp"

#include "plumb/time_text.hpp"

namespace plumb::daemon {

using json = nlohmann::json;

json sample_to_json(const storage::Sample& s) {
  json j;
  j["sensor"] = s.sensor_id;
  j["utc_ns"] = s.time.utc_ns;
  j["utc"] = format_rfc3339_utc_ms(s.time.utc_ns);
  j["x_deg"] = s.x_deg;
  j["y_deg"] = s.y_deg;
  j["quality"] = s.quality;
  j["temperature_c"] = s.temperature_c ? json(*s.temperature_c) : json(nullptr);
  if (s.corrected) {
    j["xt_deg"] = s.corrected->xt_deg;
    j["yt_deg"] = s.corrected->yt_deg;
    j["tilt_deg"] = s.corrected->tilt_deg;
    j["lean_azimuth_deg"] = s.corrected->lean_azimuth_deg;
    j["calibration_id"] = s.corrected->calibration_id;
  } else {
    j["xt_deg"] = nullptr;
    j["yt_deg"] = nullptr;
    j["tilt_deg"] = nullptr;
    j["lean_azimuth_deg"] = nullptr;
    j["calibration_id"] = nullptr;
  }
  return j;
}

std::string sample_json(const storage::Sample& s) {
  return sample_to_json(s).dump(-1, ' ', false, json::error_handler_t::replace);
}

}  // namespace plumb::daemon
