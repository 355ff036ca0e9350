// JSON scenario loader for plumbsim (format in sim/README.md); strict about unknown keys.
#include "plumb/sim/scenario_json.hpp"

#include <fmt/format.h>

#include <fstream>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <sstream>

namespace plumb::sim {
namespace {

using nlohmann::json;

struct Bad {
  std::string message;
};

void check_keys(const json& j, const std::string& where, std::initializer_list<const char*> keys) {
  if (!j.is_object()) throw Bad{fmt::format("{}: expected an object", where)};
  for (const auto& [k, v] : j.items()) {
    bool ok = false;
    std::string valid;
    for (const char* key : keys) {
      if (k == key) ok = true;
      valid += (valid.empty() ? "" : ", ") + std::string(key);
    }
    if (!ok) throw Bad{fmt::format("{}: unknown key '{}'; valid: {}", where, k, valid)};
  }
}

template <class T>
void get(const json& j, const char* key, T& out) {
  if (j.contains(key)) out = j.at(key).get<T>();
}

std::vector<ScriptedFault> faults(const json& j, const std::string& where) {
  std::vector<ScriptedFault> out;
  if (!j.is_array()) throw Bad{where + ": expected an array"};
  for (std::size_t i = 0; i < j.size(); ++i) {
    const auto& f = j[i];
    const std::string w = fmt::format("{}[{}]", where, i);
    check_keys(f, w, {"kind", "start_s", "duration_s", "start_request", "count"});
    ScriptedFault sf;
    auto kind = parse_fault_kind(f.at("kind").get<std::string>());
    if (!kind) throw Bad{w + ": unknown fault kind " + f.at("kind").dump()};
    sf.kind = *kind;
    get(f, "start_s", sf.start_s);
    get(f, "duration_s", sf.duration_s);
    get(f, "start_request", sf.start_request);
    get(f, "count", sf.count);
    out.push_back(sf);
  }
  return out;
}

SensorSpec sensor(const json& j, const std::string& w) {
  check_keys(j, w,
             {"id", "preset", "address", "tilt", "temperature", "mount", "noise_deg", "device_x",
              "device_y", "faults", "random_faults", "late_ms", "disconnect_ms", "turnaround_ms",
              "generic", "jingyan"});
  SensorSpec s;
  s.id = j.at("id").get<std::string>();
  s.preset = j.at("preset").get<std::string>();
  get(j, "address", s.address);
  if (j.contains("tilt")) {
    const auto& t = j.at("tilt");
    check_keys(t, w + ".tilt",
               {"x_deg", "y_deg", "drift_x_deg_per_h", "drift_y_deg_per_h", "sway_amplitude_deg",
                "sway_period_s", "sway_direction_deg", "thermal_amplitude_deg",
                "thermal_direction_deg", "thermal_peak_hour_utc"});
    get(t, "x_deg", s.tilt.x_deg);
    get(t, "y_deg", s.tilt.y_deg);
    get(t, "drift_x_deg_per_h", s.tilt.drift_x_deg_per_h);
    get(t, "drift_y_deg_per_h", s.tilt.drift_y_deg_per_h);
    get(t, "sway_amplitude_deg", s.tilt.sway_amplitude_deg);
    get(t, "sway_period_s", s.tilt.sway_period_s);
    get(t, "sway_direction_deg", s.tilt.sway_direction_deg);
    get(t, "thermal_amplitude_deg", s.tilt.thermal_amplitude_deg);
    get(t, "thermal_direction_deg", s.tilt.thermal_direction_deg);
    get(t, "thermal_peak_hour_utc", s.tilt.thermal_peak_hour_utc);
    if (!(s.tilt.sway_period_s > 0)) throw Bad{w + ".tilt.sway_period_s must be > 0"};
  }
  if (j.contains("temperature")) {
    const auto& t = j.at("temperature");
    check_keys(t, w + ".temperature", {"mean_c", "amplitude_c"});
    get(t, "mean_c", s.temperature.mean_c);
    get(t, "amplitude_c", s.temperature.amplitude_c);
  }
  if (j.contains("mount")) {
    const auto& m = j.at("mount");
    check_keys(m, w + ".mount", {"offset_x_deg", "offset_y_deg", "yaw_deg"});
    get(m, "offset_x_deg", s.mount.offset_x_deg);
    get(m, "offset_y_deg", s.mount.offset_y_deg);
    get(m, "yaw_deg", s.mount.yaw_deg);
  }
  if (j.contains("noise_deg")) s.noise_deg = j.at("noise_deg").get<double>();
  get(j, "device_x", s.device_x);
  get(j, "device_y", s.device_y);
  for (const auto* a : {&s.device_x, &s.device_y})
    if (*a != "+X" && *a != "-X" && *a != "+Y" && *a != "-Y")
      throw Bad{w + ": device_x/device_y must be +X, -X, +Y or -Y"};
  if (j.contains("faults")) s.faults = faults(j.at("faults"), w + ".faults");
  if (j.contains("random_faults")) {
    const auto& r = j.at("random_faults");
    check_keys(r, w + ".random_faults", {"probability", "kinds"});
    get(r, "probability", s.random_faults.probability);
    if (r.contains("kinds")) {
      for (const auto& k : r.at("kinds")) {
        auto kind = parse_fault_kind(k.get<std::string>());
        if (!kind) throw Bad{w + ".random_faults: unknown kind " + k.dump()};
        s.random_faults.kinds.push_back(*kind);
      }
    } else {
      s.random_faults.kinds = all_fault_kinds();
    }
  }
  get(j, "late_ms", s.late_ms);
  get(j, "disconnect_ms", s.disconnect_ms);
  if (j.contains("turnaround_ms")) s.turnaround_ms = j.at("turnaround_ms").get<double>();
  if (j.contains("generic")) {
    const auto& g = j.at("generic");
    check_keys(g, w + ".generic", {"function", "start_register", "type", "word_order", "scale"});
    get(g, "function", s.generic_function);
    get(g, "start_register", s.generic_start_register);
    get(g, "type", s.generic_type);
    get(g, "word_order", s.generic_word_order);
    get(g, "scale", s.generic_scale);
  }
  if (j.contains("jingyan")) {
    const auto& g = j.at("jingyan");
    check_keys(g, w + ".jingyan", {"mode", "unit"});
    get(g, "mode", s.jingyan_mode);
    get(g, "unit", s.jingyan_unit);
    if (s.jingyan_mode < 0 || s.jingyan_mode > 0xFFFF || s.jingyan_unit < 0 ||
        s.jingyan_unit > 0xFFFF)
      throw Bad{w + ".jingyan: mode and unit are register values 0..65535"};
  }
  return s;
}

}  // namespace

Result<TowerSpec> parse_scenario(const std::string& text) {
  try {
    const json root = json::parse(text);
    check_keys(root, "scenario", {"seed", "buses"});
    TowerSpec t;
    get(root, "seed", t.seed);
    const auto& buses = root.at("buses");
    for (std::size_t i = 0; i < buses.size(); ++i) {
      const auto& b = buses[i];
      const std::string w = fmt::format("buses[{}]", i);
      check_keys(b, w,
                 {"name", "protocol", "baud", "parity", "data_bits", "stop_bits", "byte_timing",
                  "turnaround_ms", "sensors", "faults"});
      BusSpec bus;
      bus.name = fmt::format("bus{}", i);
      get(b, "name", bus.name);
      get(b, "protocol", bus.protocol);
      if (!bus.protocol.empty() && bus.protocol != "modbus-rtu" && bus.protocol != "bcd" &&
          bus.protocol != "canopen" && bus.protocol != "j1939")
        throw Bad{w + ".protocol must be modbus-rtu, bcd, canopen or j1939"};
      get(b, "baud", bus.baud);
      if (b.contains("parity")) {
        const auto p = b.at("parity").get<std::string>();
        if (p != "N" && p != "E" && p != "O") throw Bad{w + ".parity must be N, E or O"};
        bus.parity = p[0];
      }
      get(b, "data_bits", bus.data_bits);
      get(b, "stop_bits", bus.stop_bits);
      get(b, "byte_timing", bus.byte_timing);
      get(b, "turnaround_ms", bus.turnaround_ms);
      if (b.contains("faults")) bus.faults = faults(b.at("faults"), w + ".faults");
      const auto& sensors = b.at("sensors");
      for (std::size_t k = 0; k < sensors.size(); ++k)
        bus.sensors.push_back(sensor(sensors[k], fmt::format("{}.sensors[{}]", w, k)));
      t.buses.push_back(std::move(bus));
    }
    return t;
  } catch (const Bad& e) {
    return fail(Errc::parse_error, e.message);
  } catch (const json::exception& e) {
    return fail(Errc::parse_error, e.what());
  }
}

Result<TowerSpec> load_scenario(const std::string& path) {
  std::ifstream in(path);
  if (!in) return fail(Errc::io_error, fmt::format("{}: cannot open", path));
  std::stringstream ss;
  ss << in.rdbuf();
  auto r = parse_scenario(ss.str());
  if (!r) return fail(Errc::parse_error, fmt::format("{}: {}", path, r.error().message));
  return r;
}

}  // namespace plumb::sim
