// SPDX-License-Identifier: Apache-2.0
#include "tower_toml.hpp"

#include <nlohmann/json.hpp>
#include <sstream>

namespace plumb::testing {

namespace {

// A TOML float: always with a decimal point.
std::string toml_float(double v) {
  std::ostringstream s;
  s.precision(15);
  s << v;
  std::string t = s.str();
  if (t.find_first_of(".eE") == std::string::npos) t += ".0";
  return t;
}

std::string quoted(const std::string& s) { return "\"" + s + "\""; }

}  // namespace

std::string tower_toml(const std::string& id,
                       const std::vector<std::pair<std::string, double>>& levels) {
  std::string t = "[tower]\nid = " + quoted(id) + "\nx_azimuth_deg = 0.0\nheight_m = 30.0\n";
  for (const auto& [name, height_m] : levels) {
    t += "[[level]]\nname = " + quoted(name) + "\nheight_m = " + toml_float(height_m) + "\n";
  }
  return t;
}

std::string modbus_bus_toml(const std::string& device, const std::string& extra,
                            int response_timeout_ms, const std::string& name) {
  return "[[bus]]\nname = " + quoted(name) +
         "\nprotocol = \"modbus-rtu\"\ndevice = " + quoted(device) +
         "\nbaud = 115200\nresponse_timeout_ms = " + std::to_string(response_timeout_ms) + "\n" +
         extra;
}

std::string sensor_toml(const std::string& id, int address, int poll_interval_ms,
                        const std::string& level, const std::string& driver,
                        const std::string& extra, const std::string& bus) {
  return sensor_table_toml(id, bus, level, address, driver) +
         "poll_interval_ms = " + std::to_string(poll_interval_ms) + "\n" + extra;
}

std::string sensor_table_toml(const std::string& id, const std::string& bus,
                              const std::string& level, int address, const std::string& driver) {
  return "[[sensor]]\nid = " + quoted(id) + "\nbus = " + quoted(bus) +
         "\nlevel = " + quoted(level) + "\ndriver = " + quoted(driver) +
         "\naddress = " + std::to_string(address) + "\n";
}

std::string storage_socket_toml(const std::string& db_path, const std::string& socket_path,
                                const std::string& storage_extra) {
  return "[storage]\npath = " + quoted(db_path) + "\n" + storage_extra +
         "[socket]\npath = " + quoted(socket_path) + "\n";
}

std::string alarm_toml(const std::string& id, const std::string& kind, const std::string& level,
                       double alarm_limit, double window_s, double persistence_s,
                       const std::string& extra) {
  return "[[alarm]]\nid = " + quoted(id) + "\nkind = " + quoted(kind) +
         "\nlevel = " + quoted(level) + "\nalarm_limit = " + toml_float(alarm_limit) +
         "\nwindow_s = " + toml_float(window_s) + "\npersistence_s = " + toml_float(persistence_s) +
         "\n" + extra;
}

std::string one_bus_scenario_json(int seed, const std::string& sensors_json) {
  return R"({"seed": )" + std::to_string(seed) +
         R"(, "buses": [{"name": "bus0", "baud": 115200, "turnaround_ms": 2, "sensors": [)" +
         sensors_json + "]}]}";
}

std::string scenario_ab_json(int seed) {
  return R"({"seed": )" + std::to_string(seed) + R"(, "buses": [{"name": "bus0", "baud": 115200,
  "turnaround_ms": 2, "sensors": [
  {"id": "a", "preset": "jingyan-tll90s", "address": 1, "tilt": {"x_deg": 0.01, "y_deg": 0.02}},
  {"id": "b", "preset": "jingyan-tll90s", "address": 2, "tilt": {"x_deg": 0.03, "y_deg": 0.04}}]}]})";
}

std::string two_bus_sensors_toml(const std::string& bus_dir, int per_bus, int poll_interval_ms,
                                 const std::string& bus_extra) {
  std::string t;
  for (const std::string b : {"0", "1"}) {
    t += modbus_bus_toml(bus_dir + "/bus" + b, bus_extra, 100, "bus" + b);
  }
  for (const std::string b : {"0", "1"}) {
    for (int i = 1; i <= per_bus; ++i) {
      t += sensor_toml("s" + b + std::to_string(i), i, poll_interval_ms, "L1", "jingyan-tll90s", "",
                       "bus" + b);
    }
  }
  return t;
}

std::string ab_config_toml(const std::string& tower_id, const std::string& bus_dir,
                           const std::string& socket_path, const std::string& db_path) {
  return tower_toml(tower_id) + modbus_bus_toml(bus_dir + "/bus0", kBusTimings) +
         sensor_toml("a", 1, 100) + sensor_toml("b", 2, 100) +
         storage_socket_toml(db_path, socket_path, "batch_max_ms = 100\n");
}

std::string two_bus_scenario_json(int seed, int per_bus) {
  nlohmann::json buses = nlohmann::json::array();
  for (int b = 0; b < 2; ++b) {
    nlohmann::json sensors = nlohmann::json::array();
    for (int i = 1; i <= per_bus; ++i) {
      sensors.push_back({{"id", "s" + std::to_string(b) + std::to_string(i)},
                         {"preset", "jingyan-tll90s"},
                         {"address", i},
                         {"tilt", {{"x_deg", 0.01 * i}, {"y_deg", -0.02 * i}}}});
    }
    buses.push_back({{"name", "bus" + std::to_string(b)},
                     {"baud", 115200},
                     {"turnaround_ms", 1},
                     {"sensors", sensors}});
  }
  return nlohmann::json{{"seed", seed}, {"buses", buses}}.dump();
}

}  // namespace plumb::testing
