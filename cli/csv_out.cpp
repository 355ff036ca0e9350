// SPDX-License-Identifier: Apache-2.0
// plumbctl's CSV output (csv_out.hpp).
#include "csv_out.hpp"

#include <fmt/format.h>

#include "plumb/time_text.hpp"

namespace plumbctl {

using json = nlohmann::ordered_json;

std::string csv_field(std::string_view text) {
  if (text.find_first_of(",\"\r\n") == std::string_view::npos) return std::string(text);
  std::string out = "\"";
  for (const char c : text) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

std::string csv_value(const json& v) {
  if (v.is_null()) return "";
  if (v.is_string()) return csv_field(v.get<std::string>());
  if (v.is_boolean()) return v.get<bool>() ? "true" : "false";
  if (v.is_number()) return v.dump();
  return csv_field(v.dump());
}

std::string csv_of(const json& obj, const char* key) {
  if (!obj.is_object()) return "";
  const auto it = obj.find(key);
  return it == obj.end() ? std::string() : csv_value(*it);
}

std::string csv_line(const std::vector<std::string>& fields) {
  std::string out;
  for (std::size_t i = 0; i < fields.size(); ++i) {
    if (i > 0) out += ',';
    out += fields[i];
  }
  return out + "\n";
}

std::string sample_csv_header() {
  return "utc,utc_ns,mono_ns,boot_id,sensor_id,x_deg,y_deg,xt_deg,yt_deg,tilt_deg,"
         "lean_azimuth_deg,temperature_c,quality,calibration_id\n";
}

std::string sample_csv_row(const json& s) {
  auto field = [&](const char* key) { return csv_of(s, key); };
  const auto t = s.find("utc_ns");
  const std::string utc = t != s.end() && t->is_number_integer()
                              ? plumb::format_rfc3339_utc_ms(t->get<std::int64_t>())
                              : std::string();
  return csv_line({utc, field("utc_ns"), field("mono_ns"), field("boot_id"), field("sensor"),
                   field("x_deg"), field("y_deg"), field("xt_deg"), field("yt_deg"),
                   field("tilt_deg"), field("lean_azimuth_deg"), field("temperature_c"),
                   field("quality"), field("calibration_id")});
}

std::string point_calibration(const json& q) {
  if (const auto ids = q.find("calibration_ids"); ids != q.end() && ids->is_array()) {
    std::string out;
    for (const auto& id : *ids) out += (out.empty() ? "" : "+") + id.dump();
    return out;
  }
  if (const auto id = q.find("calibration_id"); id != q.end() && id->is_number()) return id->dump();
  return "";
}

}  // namespace plumbctl
