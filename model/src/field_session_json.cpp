// SPDX-License-Identifier: Apache-2.0
// The JSON form of a field-session table (field_session.hpp, to_json and
// field_session_from_json; docs/calibration.md).
#include <nlohmann/json.hpp>
#include <string>

#include "plumb/model/field_session.hpp"

namespace plumb::model {

namespace {
using json = nlohmann::ordered_json;
json opt_num(const std::optional<double>& v) { return v ? json(*v) : json(nullptr); }
}  // namespace

std::string to_json(const FieldSessionTable& t) {
  json j;
  j["grouping"] = to_string(t.grouping);
  j["grouping_note"] = t.grouping_note;
  j["clock_offset_s"] = opt_num(t.clock_offset_s);
  j["format"] = to_string(t.format);
  json w = json::array();
  for (const auto& x : t.file_warnings) w.push_back({{"line", x.line}, {"message", x.message}});
  j["warnings"] = w;
  j["spread"] = {{"ok", t.spread.ok},
                 {"spread_min_deg", t.spread.spread_min_deg},
                 {"spread_max_deg", t.spread.spread_max_deg},
                 {"noise_deg", t.spread.noise_deg},
                 {"required_min_deg", t.spread.required_min_deg},
                 {"message", t.spread.message}};
  json ps = json::array();
  for (const auto& r : t.positions) {
    json flags = json::array(), notes = json::array();
    for (const auto& n : r.flags) {
      flags.push_back(to_string(n.flag));
      notes.push_back({{"flag", to_string(n.flag)}, {"message", n.message}});
    }
    json p;
    p["position"] = r.index + 1;
    p["id"] = r.id;
    p["usable"] = r.usable();
    p["mark_utc_ns"] = r.mark_utc_ns;
    p["file_time_utc_ns"] = r.file_time_utc_ns ? json(*r.file_time_utc_ns) : json(nullptr);
    p["first_line"] = r.first_line;
    p["last_line"] = r.last_line;
    p["n_observations"] = r.n_observations;
    p["method"] = r.method;
    p["has_geodetic"] = r.has_geodetic;
    p["geodetic_alpha_deg"] = r.geodetic_alpha_deg;
    p["geodetic_pitch_deg"] = r.geodetic_pitch_deg;
    p["geodetic_roll_deg"] = r.geodetic_roll_deg;
    p["geodetic_pitch_sigma_deg"] = r.geodetic_pitch_sigma_deg;
    p["geodetic_roll_sigma_deg"] = r.geodetic_roll_sigma_deg;
    p["attitude_error"] = r.attitude_error;
    p["measured_pitch_deg"] = r.measured_pitch_deg;
    p["measured_roll_deg"] = r.measured_roll_deg;
    p["measured_pitch_std_deg"] = r.measured_pitch_std_deg;
    p["measured_roll_std_deg"] = r.measured_roll_std_deg;
    p["diff_pitch_deg"] = r.diff_pitch_deg();
    p["diff_roll_deg"] = r.diff_roll_deg();
    p["n"] = r.n_used;
    p["n_window"] = r.n_window;
    p["n_bad_quality"] = r.n_bad_quality;
    p["n_moving"] = r.n_moving;
    p["window_start_utc_ns"] = r.window_start_utc_ns;
    p["window_end_utc_ns"] = r.window_end_utc_ns;
    p["temperature_c"] = opt_num(r.temperature_c);
    p["flags"] = flags;
    p["flag_notes"] = notes;
    ps.push_back(std::move(p));
  }
  j["positions"] = ps;
  return j.dump();
}

Result<FieldSessionTable> field_session_from_json(std::string_view text) {
  const json j = json::parse(text.begin(), text.end(), nullptr, false);
  if (j.is_discarded() || !j.is_object())
    return fail(Errc::parse_error, "field session table: not a JSON object");
  try {
    FieldSessionTable t;
    t.grouping = j.at("grouping").get<std::string>() == "file_times" ? GroupingRule::file_times
                                                                     : GroupingRule::marks;
    t.grouping_note = j.at("grouping_note").get<std::string>();
    if (!j.at("clock_offset_s").is_null()) t.clock_offset_s = j.at("clock_offset_s").get<double>();
    const auto fmt = observation_format_from_string(j.at("format").get<std::string>());
    if (!fmt) return fail(Errc::parse_error, "field session table: unknown format");
    t.format = *fmt;
    for (const auto& w : j.at("warnings"))
      t.file_warnings.push_back(
          {w.at("line").get<std::size_t>(), w.at("message").get<std::string>()});
    const json& s = j.at("spread");
    t.spread.ok = s.at("ok").get<bool>();
    t.spread.spread_min_deg = s.at("spread_min_deg").get<double>();
    t.spread.spread_max_deg = s.at("spread_max_deg").get<double>();
    t.spread.noise_deg = s.at("noise_deg").get<double>();
    t.spread.required_min_deg = s.at("required_min_deg").get<double>();
    t.spread.message = s.at("message").get<std::string>();
    for (const auto& p : j.at("positions")) {
      PositionRow r;
      r.index = p.at("position").get<std::size_t>() - 1;
      r.id = p.at("id").get<std::string>();
      r.mark_utc_ns = p.at("mark_utc_ns").get<std::int64_t>();
      if (!p.at("file_time_utc_ns").is_null())
        r.file_time_utc_ns = p.at("file_time_utc_ns").get<std::int64_t>();
      r.first_line = p.at("first_line").get<std::size_t>();
      r.last_line = p.at("last_line").get<std::size_t>();
      r.n_observations = p.at("n_observations").get<std::size_t>();
      r.method = p.at("method").get<std::string>();
      r.has_geodetic = p.at("has_geodetic").get<bool>();
      r.geodetic_alpha_deg = p.at("geodetic_alpha_deg").get<double>();
      r.geodetic_pitch_deg = p.at("geodetic_pitch_deg").get<double>();
      r.geodetic_roll_deg = p.at("geodetic_roll_deg").get<double>();
      r.geodetic_pitch_sigma_deg = p.at("geodetic_pitch_sigma_deg").get<double>();
      r.geodetic_roll_sigma_deg = p.at("geodetic_roll_sigma_deg").get<double>();
      r.attitude_error = p.at("attitude_error").get<std::string>();
      r.measured_pitch_deg = p.at("measured_pitch_deg").get<double>();
      r.measured_roll_deg = p.at("measured_roll_deg").get<double>();
      r.measured_pitch_std_deg = p.at("measured_pitch_std_deg").get<double>();
      r.measured_roll_std_deg = p.at("measured_roll_std_deg").get<double>();
      r.n_used = p.at("n").get<std::size_t>();
      r.n_window = p.at("n_window").get<std::size_t>();
      r.n_bad_quality = p.at("n_bad_quality").get<std::size_t>();
      r.n_moving = p.at("n_moving").get<std::size_t>();
      r.window_start_utc_ns = p.at("window_start_utc_ns").get<std::int64_t>();
      r.window_end_utc_ns = p.at("window_end_utc_ns").get<std::int64_t>();
      if (!p.at("temperature_c").is_null()) r.temperature_c = p.at("temperature_c").get<double>();
      for (const auto& n : p.at("flag_notes")) {
        const auto f = position_flag_from_string(n.at("flag").get<std::string>());
        if (!f) return fail(Errc::parse_error, "field session table: unknown flag");
        r.flags.push_back({*f, n.at("message").get<std::string>()});
      }
      t.positions.push_back(std::move(r));
    }
    return t;
  } catch (const json::exception& e) {
    return fail(Errc::parse_error, std::string("field session table: ") + e.what());
  }
}

}  // namespace plumb::model
