// SPDX-License-Identifier: Apache-2.0
// Loads and validates plumbd's TOML configuration (see config.hpp).
#include "plumb/config/config.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <toml++/toml.h>

#include "alarm_config.hpp"
#include "plumb/drivers/presets.hpp"
#include "plumb/drivers/registry.hpp"
#include "problems.hpp"
#include "suggest.hpp"
#include "uplink_config.hpp"

namespace plumb::config {
namespace {

using detail::Problems;

int line_of(const toml::node& n) { return static_cast<int>(n.source().begin.line); }

// Expands ${VAR} and ${VAR:-default} from the environment.
std::optional<std::string> expand_env(std::string_view in, std::string& error) {
  std::string out;
  std::size_t i = 0;
  while (i < in.size()) {
    if (in[i] == '$' && i + 1 < in.size() && in[i + 1] == '{') {
      const std::size_t close = in.find('}', i + 2);
      if (close == std::string_view::npos) {
        error = "unterminated ${...}";
        return std::nullopt;
      }
      std::string_view body = in.substr(i + 2, close - i - 2);
      std::optional<std::string_view> fallback;
      if (const auto d = body.find(":-"); d != std::string_view::npos) {
        fallback = body.substr(d + 2);
        body = body.substr(0, d);
      }
      const std::string name(body);
      const char* v = std::getenv(name.c_str());
      if (v != nullptr && *v != '\0') {
        out += v;
      } else if (fallback) {
        out += *fallback;
      } else {
        error = fmt::format("environment variable {} is not set (write ${{{}:-default}})", name,
                            name);
        return std::nullopt;
      }
      i = close + 1;
    } else {
      out.push_back(in[i++]);
    }
  }
  return out;
}

// Reads the keys of one table, remembering which were used, so unknown ones are reported.
class TableReader {
 public:
  TableReader(const toml::table& t, std::string prefix, Problems& p)
      : table_(t), prefix_(std::move(prefix)), problems_(p) {}

  [[nodiscard]] std::string key_path(std::string_view key) const {
    return prefix_.empty() ? std::string(key) : fmt::format("{}.{}", prefix_, key);
  }
  [[nodiscard]] int line() const { return line_of(table_); }
  [[nodiscard]] const std::string& prefix() const { return prefix_; }
  // Line of every key of this table (for cross-checks reported later).
  [[nodiscard]] std::map<std::string, int, std::less<>> key_lines() const {
    std::map<std::string, int, std::less<>> out;
    for (auto&& [k, v] : table_) out[std::string(k.str())] = static_cast<int>(k.source().begin.line);
    return out;
  }

  const toml::node* get(std::string_view key) {
    used_.insert(std::string(key));
    return table_.get(key);
  }

  bool has(std::string_view key) const { return table_.contains(key); }
  // The node of a key without marking it used (for messages).
  [[nodiscard]] const toml::node* peek(std::string_view key) const { return table_.get(key); }

  void string(std::string_view key, std::string& out, bool required = false) {
    const toml::node* n = get(key);
    if (n == nullptr) {
      if (required) missing(key, "a string");
      return;
    }
    if (const auto* s = n->as_string()) {
      std::string err;
      if (auto v = expand_env(s->get(), err)) {
        out = *v;
      } else {
        problems_.add(line_of(*n), key_path(key), err);
      }
    } else {
      wrong(*n, key, "a string");
    }
  }

  template <class Int>
  void integer(std::string_view key, Int& out, std::int64_t lo, std::int64_t hi,
               bool required = false) {
    const toml::node* n = get(key);
    if (n == nullptr) {
      if (required) missing(key, fmt::format("an integer in [{}, {}]", lo, hi));
      return;
    }
    const auto* i = n->as_integer();
    if (i == nullptr) {
      wrong(*n, key, fmt::format("an integer in [{}, {}]", lo, hi));
      return;
    }
    const std::int64_t v = i->get();
    if (v < lo || v > hi) {
      problems_.add(line_of(*n), key_path(key),
                    fmt::format("expected an integer in [{}, {}], got {}", lo, hi, v));
      return;
    }
    out = static_cast<Int>(v);
  }

  void number(std::string_view key, double& out, double lo, double hi, bool required = false) {
    const toml::node* n = get(key);
    if (n == nullptr) {
      if (required) missing(key, fmt::format("a number in [{}, {}]", lo, hi));
      return;
    }
    double v = 0.0;
    if (const auto* f = n->as_floating_point()) {
      v = f->get();
    } else if (const auto* i = n->as_integer()) {
      v = static_cast<double>(i->get());
    } else {
      wrong(*n, key, fmt::format("a number in [{}, {}]", lo, hi));
      return;
    }
    if (!(v >= lo && v <= hi)) {
      problems_.add(line_of(*n), key_path(key),
                    fmt::format("expected a number in [{}, {}], got {}", lo, hi, v));
      return;
    }
    out = v;
  }

  void boolean(std::string_view key, bool& out) {
    const toml::node* n = get(key);
    if (n == nullptr) return;
    if (const auto* b = n->as_boolean()) {
      out = b->get();
    } else {
      wrong(*n, key, "true or false");
    }
  }

  // One of a fixed set of words.
  void choice(std::string_view key, std::string& out, std::span<const std::string_view> valid,
              bool required = false) {
    const toml::node* n = table_.get(key);
    std::string v = out;
    string(key, v, required);
    if (n == nullptr || !n->is_string()) return;
    if (std::find(valid.begin(), valid.end(), v) == valid.end()) {
      problems_.add(line_of(*n), key_path(key),
                    fmt::format("expected one of {}, got '{}'{}", drivers::join_names(valid), v,
                                detail::did_you_mean(v, {valid.begin(), valid.end()})));
      return;
    }
    out = v;
  }

  // Reports keys this reader never asked for.
  // An unknown key near a known one (edit distance) says which it probably is.
  void finish() {
    const std::vector<std::string> known(used_.begin(), used_.end());
    for (auto&& [k, v] : table_) {
      if (used_.count(std::string(k.str())) == 0) {
        problems_.add(static_cast<int>(k.source().begin.line), key_path(k.str()),
                      fmt::format("unknown key{}", detail::did_you_mean(k.str(), known)));
      }
    }
  }

  void missing(std::string_view key, std::string_view what) {
    problems_.add(line(), key_path(key), fmt::format("missing; expected {}", what));
  }
  void wrong(const toml::node& n, std::string_view key, std::string_view what) {
    problems_.add(line_of(n), key_path(key),
                  fmt::format("expected {}, got {}", what,
                              detail::toml_type_phrase(toml_type_name(n.type()))));
  }

  static std::string_view toml_type_name(toml::node_type t) {
    switch (t) {
      case toml::node_type::string: return "string";
      case toml::node_type::integer: return "integer";
      case toml::node_type::floating_point: return "floating-point number";
      case toml::node_type::boolean: return "boolean";
      case toml::node_type::array: return "array";
      case toml::node_type::table: return "table";
      default: return "date/time";
    }
  }

 private:
  const toml::table& table_;
  std::string prefix_;
  Problems& problems_;
  std::set<std::string> used_;
};

// Iterates an array of tables ([[bus]]) with a reader per element.
template <class F>
void each_table(TableReader& root, std::string_view key, Problems& problems, F&& f) {
  const toml::node* n = root.get(key);
  if (n == nullptr) return;
  const auto* arr = n->as_array();
  if (arr == nullptr) {
    problems.add(line_of(*n), key, fmt::format("expected an array of tables ([[{}]])", key));
    return;
  }
  std::size_t idx = 0;
  for (const toml::node& el : *arr) {
    const auto* t = el.as_table();
    if (t == nullptr) {
      problems.add(line_of(el), fmt::format("{}[{}]", key, idx), "expected a table");
    } else {
      TableReader r(*t, fmt::format("{}[{}]", key, idx), problems);
      f(r, *t);
      r.finish();
    }
    ++idx;
  }
}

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

void read_tower(TableReader& root, Config& c, Problems& problems) {
  const toml::node* n = root.get("tower");
  if (n == nullptr || !n->is_table()) {
    problems.add(n ? line_of(*n) : 1, "tower", "missing; expected a [tower] table");
    return;
  }
  TableReader r(*n->as_table(), "tower", problems);
  r.string("id", c.tower.id, true);
  r.number("x_azimuth_deg", c.tower.x_azimuth_deg, 0.0, 360.0, true);
  r.number("height_m", c.tower.height_m, 0.0, 2000.0, true);
  // conventions.md §5, "Base segment": how the axis runs from the base up to the lowest level.
  std::string base = "fixed";
  static constexpr std::string_view kBases[] = {"fixed", "rotating"};
  r.choice("base", base, kBases);
  c.tower.base = base == "rotating" ? TowerBase::rotating : TowerBase::fixed;
  r.finish();
}

void read_bus(TableReader& r, Config& c, Problems& problems) {
  Bus b;
  b.line = r.line();
  b.key = r.prefix();
  b.key_lines = r.key_lines();
  static constexpr std::string_view kProtocols[] = {"modbus-rtu", "bcd", "canopen", "j1939"};
  r.string("name", b.name, true);
  r.choice("protocol", b.protocol, kProtocols, true);
  b.options.protocol = b.protocol;
  if (is_can_protocol(b.protocol)) {
    // drivers/can_bus.hpp: "can0" opens CAN_RAW, "unix:PATH" a simulated segment (plumbsim).
    b.can.protocol = b.protocol;
    r.string("interface", b.can.interface, true);
    r.integer("response_timeout_ms", b.options.response_timeout_ms, 10, 10'000);
    if (b.protocol == "canopen") {
      std::string trigger = "sync";
      static constexpr std::string_view kTriggers[] = {"sync", "event_timer"};
      r.choice("tpdo_trigger", trigger, kTriggers);
      b.can.trigger = trigger == "event_timer" ? drivers::TpdoTrigger::event_timer
                                                : drivers::TpdoTrigger::sync;
      // 0x1800 sub 5 is a u16 in ms (CiA 301 §7.5.2.35).
      r.integer("event_timer_ms", b.can.event_timer_ms, 1, 0xFFFF);
      r.boolean("configure_tpdo", b.can.configure_tpdo);
      r.integer("sdo_timeout_ms", b.can.sdo_timeout_ms, 1, 10'000);
      r.integer("heartbeat_timeout_ms", b.can.heartbeat_timeout_ms, 0, 600'000);
    }
  } else {
    auto& s = b.options.serial;
    r.string("device", s.device, !b.protocol.empty());
    r.integer("baud", s.baud, 1200, 4'000'000);
    std::string parity(1, s.parity);
    static constexpr std::string_view kParity[] = {"N", "E", "O"};
    r.choice("parity", parity, kParity);
    s.parity = parity.empty() ? 'N' : parity[0];
    r.integer("data_bits", s.data_bits, 7, 8);
    r.integer("stop_bits", s.stop_bits, 1, 2);
    r.integer("response_timeout_ms", b.options.response_timeout_ms, 10, 10'000);
    r.integer("byte_timeout_ms", b.options.byte_timeout_ms, 1, 10'000);
    r.integer("inter_request_pause_ms", b.options.inter_request_pause_ms, 0, 10'000);
    r.integer("turnaround_ms", b.turnaround_ms, 0, 10'000);
    r.boolean("rs485_mode", b.options.rs485_mode);
  }
  if (const toml::node* g = r.get("gpio")) {
    if (const auto* gt = g->as_table()) {
      TableReader gr(*gt, r.key_path("gpio"), problems);
      gr.string("chip", b.gpio.chip, true);
      unsigned line = 0;
      if (gr.has("de_re_line")) {
        gr.integer("de_re_line", line, 0, 1023);
        b.gpio.de_re_line = line;
      }
      if (gr.has("power_line")) {
        gr.integer("power_line", line, 0, 1023);
        b.gpio.power_line = line;
      }
      gr.boolean("power_active_low", b.gpio.power_active_low);
      static constexpr std::string_view kPowerKeys[] = {"power_cycle_after", "power_off_ms",
                                                        "power_settle_ms", "power_min_interval_ms"};
      gr.integer("power_cycle_after", b.gpio.power_cycle_after, 1, 1000);
      gr.integer("power_off_ms", b.gpio.power_off_ms, 1, 3'600'000);
      gr.integer("power_settle_ms", b.gpio.power_settle_ms, 0, 3'600'000);
      gr.integer("power_min_interval_ms", b.gpio.power_min_interval_ms, 0, 86'400'000);
      if (!b.gpio.power_line) {
        for (auto k : kPowerKeys) {
          if (gr.has(k)) {
            problems.add(line_of(*gt->get(k)), gr.key_path(k), "needs power_line on this bus");
          }
        }
      }
      if (b.gpio.de_re_line && is_can_protocol(b.protocol)) {
        problems.add(line_of(*gt->get("de_re_line")), gr.key_path("de_re_line"),
                     fmt::format("a CAN bus has no RS-485 direction line (protocol {})",
                                 b.protocol));
      }
      gr.finish();
    } else {
      problems.add(line_of(*g), r.key_path("gpio"), "expected a table");
    }
  }
  c.buses.push_back(std::move(b));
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

void read_sensor(TableReader& r, Config& c, Problems& problems) {
  Sensor s;
  s.line = r.line();
  s.key = r.prefix();
  s.key_lines = r.key_lines();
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

void read_sections(TableReader& root, Config& c, Problems& problems) {
  if (const toml::node* n = root.get("uplink")) {
    read_uplink(*n, c.tower.id, c.uplink,
                [&](int line, std::string_view key, std::string_view what) {
                  problems.add(line, key, what);
                });
  }
  if (const toml::node* n = root.get("storage")) {
    if (const auto* t = n->as_table()) {
      TableReader r(*t, "storage", problems);
      r.string("path", c.storage.path);
      r.integer("raw_retention_days", c.storage.raw_retention_days, 1, 36'500);
      r.integer("max_size_mb", c.storage.max_size_mb, 1, 1'000'000);
      r.integer("batch_max_samples", c.storage.batch_max_samples, 1, 100'000);
      r.integer("batch_max_ms", c.storage.batch_max_ms, 0, 60'000);
      r.integer("durability_window_s", c.storage.durability_window_s, 1, 300);
      r.number("card_endurance_tbw", c.storage.card_endurance_tbw, 0.0, 1e6);
      // The power-fail input: the line's asserting edge, electrical (a supervisor's PFO
      // output is active-low: falling). Line and edge mean nothing without the chip; an
      // empty chip ("${PLUMB_PF_CHIP:-}") is no input.
      r.string("power_fail_chip", c.storage.power_fail_chip);
      static constexpr std::string_view kEdges[] = {"falling", "rising"};
      std::string edge = "falling";
      r.choice("power_fail_edge", edge, kEdges);
      c.storage.power_fail_rising = edge == "rising";
      if (c.storage.power_fail_chip.empty()) {
        for (std::string_view k : {"power_fail_line", "power_fail_edge"}) {
          if (r.has(k)) {
            (void)r.get(k);
            problems.add(line_of(*t->get(k)), r.key_path(k), "needs power_fail_chip");
          }
        }
      } else {
        c.storage.power_fail_key_line = line_of(*t->get("power_fail_chip"));
        r.integer("power_fail_line", c.storage.power_fail_line, 0, 1023, true);
      }
      r.finish();
    }
  }
  if (const toml::node* n = root.get("socket")) {
    if (const auto* t = n->as_table()) {
      TableReader r(*t, "socket", problems);
      r.string("path", c.socket.path);
      r.string("read_group", c.socket.read_group);
      r.string("admin_group", c.socket.admin_group);
      std::string mode;
      r.string("mode", mode);
      if (!mode.empty()) {
        char* end = nullptr;
        const unsigned long m = std::strtoul(mode.c_str(), &end, 8);
        if (*end != '\0' || m > 0777) {
          problems.add(line_of(*t->get("mode")), "socket.mode",
                       fmt::format("expected an octal mode such as \"0660\", got '{}'", mode));
        } else {
          c.socket.mode = static_cast<unsigned>(m);
        }
      }
      r.integer("max_clients", c.socket.max_clients, 1, 1024);
      r.integer("reserved_admin_clients", c.socket.reserved_admin_clients, 0, 1023);
      r.integer("max_clients_per_uid", c.socket.max_clients_per_uid, 1, 1024);
      r.integer("idle_timeout_s", c.socket.idle_timeout_s, 0, 86'400);
      if (c.socket.reserved_admin_clients >= c.socket.max_clients) {
        const toml::node* k = t->get("reserved_admin_clients");
        problems.add(k ? line_of(*k) : line_of(*t), "socket.reserved_admin_clients",
                     fmt::format("{} reserved of {} max_clients leaves none for the read group; "
                                 "expected fewer than max_clients",
                                 c.socket.reserved_admin_clients, c.socket.max_clients));
      }
      r.finish();
    }
  }
  if (const toml::node* n = root.get("calibration")) {
    if (const auto* t = n->as_table()) {
      TableReader r(*t, "calibration", problems);
      r.number("settled_window_s", c.calibration.settled_window_s, 1.0, 3600.0);
      r.number("sensor_noise_deg", c.calibration.sensor_noise_deg, 1e-5, 1.0);
      r.number("max_sigma_deg", c.calibration.max_sigma_deg, 1e-4, 1.0);
      r.finish();
    }
  }
  if (const toml::node* n = root.get("logging")) {
    if (const auto* t = n->as_table()) {
      TableReader r(*t, "logging", problems);
      static constexpr std::string_view kLevels[] = {"trace", "debug", "info", "warning",
                                                     "error"};
      r.choice("level", c.logging.level, kLevels);
      r.integer("repeat_suppress_s", c.logging.repeat_suppress_s, 0, 86'400);
      r.finish();
    }
  }
}

// Cross-section checks: references, duplicates, addresses, bus capacity.
void cross_check(const Config& c, Problems& problems) {
  std::set<std::string> names;
  for (const auto& l : c.levels) {
    if (l.name.empty()) continue;  // reported as missing
    if (!names.insert(l.name).second) {
      problems.add(line_of_key(l, "name"), l.key + ".name", fmt::format("level '{}' defined twice", l.name));
    }
    if (c.tower.height_m > 0.0 && l.height_m > c.tower.height_m) {
      problems.add(line_of_key(l, "height_m"), l.key + ".height_m",
                   fmt::format("level '{}' at {} m is above the tower height {} m", l.name,
                               l.height_m, c.tower.height_m));
    }
  }
  names.clear();
  for (const auto& b : c.buses) {
    if (b.name.empty()) continue;
    if (!names.insert(b.name).second) {
      problems.add(line_of_key(b, "name"), b.key + ".name", fmt::format("bus '{}' defined twice", b.name));
    }
  }
  names.clear();
  std::map<std::pair<std::string, std::int64_t>, std::string> addresses;
  std::map<std::string, double> load;  // bus -> fraction of time busy
  for (const auto& s : c.sensors) {
    if (s.id.empty() || s.bus.empty()) continue;  // reported as missing
    if (!names.insert(s.id).second) {
      problems.add(line_of_key(s, "id"), s.key + ".id", fmt::format("sensor '{}' defined twice", s.id));
    }
    const Bus* bus = c.find_bus(s.bus);
    if (bus == nullptr) {
      problems.add(line_of_key(s, "bus"), s.key + ".bus",
                   fmt::format("sensor '{}' is on bus '{}', which is not defined", s.id, s.bus));
      continue;
    }
    if (!s.level.empty() && c.find_level(s.level) == nullptr) {
      problems.add(line_of_key(s, "level"), s.key + ".level",
                   fmt::format("sensor '{}' is at level '{}', which is not defined", s.id,
                               s.level));
    }
    auto proto = drivers::protocol_of(s.driver.driver);
    if (!proto) proto = drivers::can_protocol_of(s.driver.driver);
    if (proto && !bus->protocol.empty() && *proto != bus->protocol) {
      problems.add(line_of_key(s, "driver"), s.key + ".driver",
                   fmt::format("driver '{}' speaks {}, but bus '{}' is {}", s.driver.driver,
                               *proto, bus->name, bus->protocol));
    }
    if (s.resolved_address >= 0) {
      auto [it, fresh] = addresses.try_emplace({s.bus, s.resolved_address}, s.id);
      if (!fresh) {
        problems.add(line_of_key(s, "address"), s.key + ".address",
                     fmt::format("sensors '{}' and '{}' both use address {} on bus '{}'",
                                 it->second, s.id, s.resolved_address, s.bus));
      }
    }
    if (!is_can_protocol(bus->protocol)) {
      load[s.bus] += estimated_transaction_ms(*bus, s) / static_cast<double>(s.poll_interval_ms);
    }
  }
  for (const auto& [bus_name, fraction] : load) {
    if (fraction > 1.0) {
      const Bus* bus = c.find_bus(bus_name);
      problems.add(line_of_key(*bus, "baud"), bus->key + ".baud",
                   fmt::format("bus '{}' cannot serve its sensors' poll intervals: they need "
                               "{:.0f} % of the bus time at {} baud (estimated from frame "
                               "sizes and turnaround_ms = {}); lengthen poll_interval_ms",
                               bus_name, fraction * 100.0, bus->options.serial.baud,
                               bus->turnaround_ms));
    }
  }
}

}  // namespace

bool is_can_protocol(std::string_view protocol) noexcept {
  return drivers::is_can_protocol(protocol);  // the drivers' one protocol table
}

const Bus* Config::find_bus(std::string_view name) const {
  for (const auto& b : buses) {
    if (b.name == name) return &b;
  }
  return nullptr;
}

const Level* Config::find_level(std::string_view name) const {
  for (const auto& l : levels) {
    if (l.name == name) return &l;
  }
  return nullptr;
}

std::string ConfigProblem::text() const {
  if (key.empty()) return fmt::format("{}:{}: {}", file, line, message);
  return fmt::format("{}:{}: key '{}': {}", file, line, key, message);
}

std::string ConfigError::message() const {
  std::string out;
  for (const auto& p : problems) {
    if (!out.empty()) out += '\n';
    out += p;
  }
  return out;
}

Result<Config, ConfigError> parse(std::string_view toml_text, std::string_view name) {
  Problems problems{std::string(name)};
  toml::table root;
  try {
    root = toml::parse(toml_text, name);
  } catch (const toml::parse_error& e) {
    problems.add(static_cast<int>(e.source().begin.line), "",
                 fmt::format("TOML syntax error: {}", e.description()));
    return unexpected(problems.take());
  }

  Config c;
  c.source = std::string(name);
  TableReader r(root, "", problems);
  read_tower(r, c, problems);
  each_table(r, "level", problems, [&](TableReader& lr, const toml::table&) {
    Level l;
    l.line = lr.line();
    l.key = lr.prefix();
    l.key_lines = lr.key_lines();
    lr.string("name", l.name, true);
    lr.number("height_m", l.height_m, 0.0, 2000.0, true);
    c.levels.push_back(std::move(l));
  });
  each_table(r, "bus", problems,
             [&](TableReader& br, const toml::table&) { read_bus(br, c, problems); });
  each_table(r, "sensor", problems,
             [&](TableReader& sr, const toml::table&) { read_sensor(sr, c, problems); });
  read_sections(r, c, problems);
  for (const char* k : detail::kAlarmRootKeys) (void)r.get(k);  // read by alarm_config.cpp
  r.finish();
  std::sort(c.levels.begin(), c.levels.end(),
            [](const Level& a, const Level& b) { return a.height_m < b.height_m; });
  std::vector<detail::AlarmProblem> alarm_problems;
  detail::read_alarm_config(root, c, alarm_problems);
  for (const auto& p : alarm_problems) problems.add(p.line, p.key, p.what);
  // Cross-checks run even after errors of single keys, so one run reports every problem;
  // they skip what a single-key error left empty (config_checks: nothing said twice).
  cross_check(c, problems);
  if (!problems.empty()) return unexpected(problems.take());
  return c;
}

Result<Config, ConfigError> load_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    const std::string why = std::strerror(errno);
    return unexpected(ConfigError{{fmt::format("{}: cannot open: {}", path, why)},
                                  {ConfigProblem{path, 0, "", "cannot open: " + why}}});
  }
  std::ostringstream buf;
  buf << in.rdbuf();
  return parse(buf.str(), path);
}

}  // namespace plumb::config
