// SPDX-License-Identifier: Apache-2.0
// One [[sensor]] table: identity, axes, the optional bracket offset and temperature
// coefficients, driver options, and the driver's own check of them (docs/config.md).
#include <fmt/format.h>

#include <optional>
#include <string>
#include <string_view>
#include <utility>

#include "plumb/drivers/can_bus.hpp"
#include "plumb/drivers/presets.hpp"
#include "readers.hpp"

namespace plumb::config::detail {
namespace {

std::optional<AxisSource> parse_axis(std::string_view s) {
  // "+dev_x", "-dev_y", "dev_x" (conventions.md §4).
  AxisSource a;
  if (!s.empty() && (s.front() == '+' || s.front() == '-')) {
    a.negate = s.front() == '-';
    s.remove_prefix(1);
  }
  if (s == "dev_x") {
    a.from_device_y = false;
  } else if (s == "dev_y") {
    a.from_device_y = true;
  } else {
    return std::nullopt;
  }
  return a;
}

// Checks the driver name, address and option overrides against the driver's preset,
// exactly as the daemon will resolve them, and records the effective address.
void resolve_driver(TableReader& r, Sensor& s, Problems& problems) {
  if (s.driver.driver.empty()) return;
  const toml::node* n = r.get("driver");
  const int line = n ? line_of(*n) : r.line();
  auto proto = drivers::protocol_of(s.driver.driver);
  if (!proto) {
    if (auto can = drivers::can_protocol_of(s.driver.driver)) {
      // The node id / source address is checked by the CAN bus itself, as the daemon adds it.
      drivers::CanBusOptions co;
      co.protocol = *can;
      if (auto bus = drivers::make_can_bus(co)) {
        if (auto i = (*bus)->add_sensor(s.driver); !i) {
          problems.add(line_of_key(s, s.key_lines.count("address") ? "address" : "driver"),
                       r.key_path(s.key_lines.count("address") ? "address" : "driver"),
                       i.error().message);
        }
      }
      s.resolved_address = s.driver.address;
      return;
    }
    problems.add(line, r.key_path("driver"),
                 fmt::format("{}; CAN: {}, {}, {}", proto.error().message, drivers::kDriverCia410,
                             drivers::kDriverJ1939Ssi, drivers::kDriverJ1939Ssi2));
    return;
  }
  // The refusal names the key it is about (address, options.K), at that key's line.
  auto refused = [&](const std::string& message) {
    const std::string key = detail::driver_error_key(message, s.key_lines.count("options") > 0);
    const auto dot = key.find('.');
    int at = line;
    if (key != "driver") at = line_of_key(s, key.substr(0, dot));
    if (dot != std::string::npos) {
      if (const auto* o = r.peek("options"); o != nullptr && o->is_table()) {
        if (const auto* k = o->as_table()->get(key.substr(dot + 1))) at = line_of(*k);
      }
    }
    problems.add(at, r.key_path(key), message);
  };
  if (*proto == drivers::kProtocolModbus) {
    if (auto m = drivers::resolve_modbus_sensor(s.driver)) {
      s.resolved_address = m->address;
    } else {
      refused(m.error().message);
    }
  } else if (*proto == drivers::kProtocolBcd) {
    if (auto b = drivers::resolve_bcd_sensor(s.driver)) {
      s.resolved_address = static_cast<int>(b->address);
    } else {
      refused(b.error().message);
    }
  } else {
    s.resolved_address = s.driver.address;
  }
}

// The optional surveyed bracket offset (conventions.md §6): both tilts or neither; the yaw
// correction only with them. A bracket more than 10 deg off the tower axis is a wrong unit
// or a typo, not a survey (the model's own limit is 45 deg).
void read_bracket_offset(TableReader& r, Sensor& s, Problems& problems) {
  const toml::node* bx = r.get("bracket_offset_x_deg");
  const toml::node* by = r.get("bracket_offset_y_deg");
  const toml::node* byaw = r.get("bracket_yaw_correction_deg");
  if (bx == nullptr && by == nullptr && byaw == nullptr) return;
  BracketOffset b;
  r.number("bracket_offset_x_deg", b.x_deg, -10.0, 10.0);
  r.number("bracket_offset_y_deg", b.y_deg, -10.0, 10.0);
  r.number("bracket_yaw_correction_deg", b.yaw_correction_deg, -45.0, 45.0);
  if (bx == nullptr || by == nullptr) {
    const toml::node* given = bx != nullptr ? bx : (by != nullptr ? by : byaw);
    const char* absent = bx == nullptr ? "bracket_offset_x_deg" : "bracket_offset_y_deg";
    problems.add(line_of(*given), r.key_path(absent),
                 "missing; a surveyed bracket offset needs both bracket_offset_x_deg and "
                 "bracket_offset_y_deg");
    return;
  }
  s.bracket = b;
}

// The optional temperature coefficients (conventions.md §6, "Temperature"): both
// coefficients and the reference temperature, or none. A MEMS zero drifts by thousandths of
// a degree per degree Celsius; more than 0.1 deg/C is a unit error.
void read_temperature(TableReader& r, Sensor& s, Problems& problems) {
  static constexpr std::string_view kKeys[] = {"temp_coeff_x_deg_per_c", "temp_coeff_y_deg_per_c",
                                               "temp_ref_c"};
  const toml::node* given = nullptr;
  std::string_view absent;
  for (auto k : kKeys) {
    if (const toml::node* n = r.get(k)) {
      if (given == nullptr) given = n;
    } else if (absent.empty()) {
      absent = k;
    }
  }
  if (given == nullptr) return;
  TemperatureCoefficients t;
  r.number("temp_coeff_x_deg_per_c", t.coeff_x_deg_per_c, -0.1, 0.1);
  r.number("temp_coeff_y_deg_per_c", t.coeff_y_deg_per_c, -0.1, 0.1);
  r.number("temp_ref_c", t.ref_c, -60.0, 100.0);
  if (!absent.empty()) {
    problems.add(line_of(*given), r.key_path(absent),
                 "missing; temperature compensation needs temp_coeff_x_deg_per_c, "
                 "temp_coeff_y_deg_per_c and temp_ref_c together");
    return;
  }
  s.temperature = t;
}

// A sensor with temperature coefficients needs a driver that reports a temperature (the
// resolved register map or BCD layout has one); CAN drivers report none.
void check_temperature_source(TableReader& r, const Sensor& s, Problems& problems) {
  if (!s.temperature || s.driver.driver.empty()) return;
  bool has_temperature = false;
  bool known = false;
  if (auto proto = drivers::protocol_of(s.driver.driver)) {
    if (*proto == drivers::kProtocolModbus) {
      if (auto m = drivers::resolve_modbus_sensor(s.driver)) {
        known = true;
        has_temperature = m->map.temperature.has_value();
      }
    } else if (*proto == drivers::kProtocolBcd) {
      if (auto b = drivers::resolve_bcd_sensor(s.driver)) {
        known = true;
        for (const auto& f : b->layout)
          if (f.role == drivers::bcd::FieldRole::temperature) has_temperature = true;
      }
    }
  } else if (drivers::can_protocol_of(s.driver.driver)) {
    known = true;  // the CiA 410 and J1939 slope messages carry no temperature field
  }
  if (known && !has_temperature) {
    problems.add(line_of_key(s, "temp_coeff_x_deg_per_c"), r.key_path("temp_coeff_x_deg_per_c"),
                 fmt::format("driver '{}' reports no temperature, so its readings cannot be "
                             "temperature compensated (a Modbus map needs "
                             "temperature_register_offset, a BCD layout a t field)",
                             s.driver.driver));
  }
}

}  // namespace

void read_sensor(TableReader& r, Config& c, Problems& problems) {
  Sensor s;
  locate(r, s);
  r.string("id", s.id, true);
  s.driver.id = s.id;
  r.string("bus", s.bus, true);
  r.string("level", s.level, true);
  r.string("driver", s.driver.driver, true);
  r.integer("address", s.driver.address, 0, 0xFFFF'FFFFLL);
  r.integer("poll_interval_ms", s.poll_interval_ms, 10, 3'600'000);
  r.number("yaw_deg", s.nominal_yaw_deg, -360.0, 360.0);
  r.number("range_deg", s.range_deg, 0.001, 180.0);
  r.number("max_step_deg", s.max_step_deg, 0.0001, 180.0);
  if (r.has("calibration_noise_deg")) {
    double noise = 0.0;
    r.number("calibration_noise_deg", noise, 1e-5, 1.0);
    if (noise > 0.0) s.calibration_noise_deg = noise;
  }
  read_bracket_offset(r, s, problems);
  read_temperature(r, s, problems);
  std::string type = "asin";
  static constexpr std::string_view kTypes[] = {"asin", "atan"};
  r.choice("type", type, kTypes);
  s.type = type == "atan" ? SensorType::atan : SensorType::asin;
  for (auto [key, target] : {std::pair{"x", &s.x}, std::pair{"y", &s.y}}) {
    std::string v;
    const toml::node* n = r.get(key);
    if (n == nullptr) continue;
    r.string(key, v);
    if (!n->is_string()) continue;
    if (auto a = parse_axis(v)) {
      *target = *a;
    } else {
      problems.add(line_of(*n), r.key_path(key),
                   fmt::format("expected +dev_x, -dev_x, +dev_y or -dev_y, got '{}'", v));
    }
  }
  if (s.x.from_device_y == s.y.from_device_y) {
    problems.add(line_of_key(s, s.key_lines.count("y") ? "y" : "x"), r.key_path("y"),
                 "x and y map the same device axis");
  }
  if (const toml::node* o = r.get("options")) {
    if (const auto* ot = o->as_table()) {
      for (auto&& [k, v] : *ot) {
        std::string text;
        if (const auto* str = v.as_string()) {
          text = str->get();
        } else if (const auto* i = v.as_integer()) {
          text = std::to_string(i->get());
        } else if (const auto* f = v.as_floating_point()) {
          text = fmt::format("{}", f->get());
        } else if (const auto* b = v.as_boolean()) {
          text = b->get() ? "true" : "false";
        } else {
          problems.add(line_of(v), fmt::format("{}.{}", r.key_path("options"), k.str()),
                       "expected a string, number or boolean");
          continue;
        }
        s.driver.options[std::string(k.str())] = text;
      }
    } else {
      problems.add(line_of(*o), r.key_path("options"), "expected a table");
    }
  }
  resolve_driver(r, s, problems);
  check_temperature_source(r, s, problems);
  c.sensors.push_back(std::move(s));
}

}  // namespace plumb::config::detail
