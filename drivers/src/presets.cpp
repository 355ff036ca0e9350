// SPDX-License-Identifier: Apache-2.0
// Device presets (docs/devices.md §1, §2) and the resolution of a sensor's options against them.
#include "plumb/drivers/presets.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cstdlib>

namespace plumb::drivers {
namespace {

using modbus::RegisterMap;
using modbus::ValueField;
using modbus::ValueType;
using modbus::WordOrder;

// WitMotion WT901C-485 (docs/devices.md §1): slave 0x50, function 0x03, 0x3D roll (X), 0x3E pitch
// (Y), 0x40 temperature in 0.01 degC, int16 big endian, angle = raw / 32768 * 180. One read
// of 0x3D..0x40 (4 registers) carries X, Y and the temperature.
RegisterMap witmotion_map() {
  RegisterMap m;
  m.function = modbus::kReadHoldingRegisters;
  m.start_register = 0x3D;
  m.x = {0, ValueType::int16, WordOrder::abcd, 180.0 / 32768.0, 0.0};
  m.y = {1, ValueType::int16, WordOrder::abcd, 180.0 / 32768.0, 0.0};
  m.temperature = ValueField{3, ValueType::int16, WordOrder::abcd, 0.01, 0.0};
  m.min_deg = -180.0;  // the int16 encoding spans [-180, 180)
  m.max_deg = 180.0;
  return m;
}

// JingYan TLL90S (docs/devices.md, "JingYan TLL90S"): X int32 in 0x0066/0x0067 high word
// first, Y in 0x0068/0x0069, 1 count = 0.001 deg; no temperature register is documented. Its
// measuring range is not documented: +-90 deg (the limit of an axis tilt) by default,
// configurable. The counts are 0.001 deg only in dual-axis mode (0x0064 = 1) with the unit
// degrees (0x0065 = 0): both are checked before the axes are read.
RegisterMap jingyan_map() {
  RegisterMap m;
  m.checks = {
      {0x64, 1, "tilt mode", {{0, "single axis"}, {1, "dual axis"}}},
      {0x65, 0, "unit", {{0, "deg"}, {1, "mm/m"}, {2, "slope"}}},
  };
  m.function = modbus::kReadHoldingRegisters;
  m.start_register = 0x66;
  m.x = {0, ValueType::int32, WordOrder::abcd, 0.001, 0.0};
  m.y = {2, ValueType::int32, WordOrder::abcd, 0.001, 0.0};
  m.min_deg = -90.0;
  m.max_deg = 90.0;
  return m;
}

// A generic map: every field is meant to be set by options.
RegisterMap generic_map() {
  RegisterMap m;
  m.x = {0, ValueType::int16, WordOrder::abcd, 1.0, 0.0};
  m.y = {1, ValueType::int16, WordOrder::abcd, 1.0, 0.0};
  return m;
}

const std::vector<ModbusPreset>& modbus_table() {
  static const std::vector<ModbusPreset> kTable{
      {"jingyan-tll90s", "JingYan TLL90S, int32 0.001 deg at 0x66", 1, jingyan_map()},
      {"modbus-generic", "generic Modbus RTU register map (set it with options)", 1, generic_map()},
      {"witmotion-wt901c-485", "WitMotion WT901C-485 / HWT901B-485, 0x3D roll, 0x3E pitch", 0x50,
       witmotion_map()},
  };
  return kTable;
}

// Bewis / RION read-XY replies (docs/devices.md §2 table). The measuring ranges of these models
// are order options not given in docs/devices.md: +-90 deg by default, configurable.
const std::vector<BcdPreset>& bcd_table() {
  static const std::vector<BcdPreset> kTable{
      {"bewis-bwm826",
       "Bewis BWM826, 2-byte address, X/Y SXXX.XXXX",
       0,
       {bcd::kHeaderBewis, 2, bcd::AddressOrder::big_endian},
       "x:4:4,y:4:4,skip:4",
       -90.0,
       90.0},
      {"bewis-lis344",
       "Bewis LIS344, 1-byte address, X/Y SXXX.XX",
       0,
       {bcd::kHeaderBewis, 1, bcd::AddressOrder::big_endian},
       "x:3:2,y:3:2,skip:3",
       -90.0,
       90.0},
      {"rion-sca126t",
       "RION SCA126T / ACA826T, X/Y SXXX.XX, temperature SXX.XXX",
       0,
       {bcd::kHeaderRion, 1, bcd::AddressOrder::big_endian},
       "x:3:2,y:3:2,t:3:3",
       -90.0,
       90.0},
  };
  return kTable;
}

constexpr std::string_view kModbusKeys[] = {
    "function",
    "start_register",
    "x_offset",
    "y_offset",
    "type",
    "word_order",
    "scale",
    "offset",
    "temperature_register_offset",
    "temperature_type",
    "temperature_word_order",
    "temperature_scale",
    "temperature_offset_c",
    "min_deg",
    "max_deg",
};
constexpr std::string_view kBcdKeys[] = {
    "header", "address_width", "address_order", "layout", "min_deg", "max_deg",
};

DriverResult<long> parse_int(std::string_view key, const std::string& text) {
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(text.c_str(), &end, 0);  // base 0: accepts 0x3D
  if (errno != 0 || end == text.c_str() || *end != '\0')
    return driver_fail(DriverErrc::invalid_config,
                       fmt::format("option {}: '{}' is not an integer", key, text));
  return v;
}

DriverResult<double> parse_double(std::string_view key, const std::string& text) {
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(text.c_str(), &end);
  if (errno != 0 || end == text.c_str() || *end != '\0')
    return driver_fail(DriverErrc::invalid_config,
                       fmt::format("option {}: '{}' is not a number", key, text));
  return v;
}

DriverStatus check_keys(const SensorOptions& o, std::span<const std::string_view> keys) {
  for (const auto& [k, v] : o.options) {
    if (std::find(keys.begin(), keys.end(), k) == keys.end())
      return driver_fail(DriverErrc::invalid_config,
                         fmt::format("sensor {}: unknown option '{}' for driver {}; valid: {}",
                                     o.id, k, o.driver, join_names(keys)));
  }
  return {};
}

std::vector<std::string_view> all_names() {
  std::vector<std::string_view> n;
  for (const auto& p : modbus_table()) n.push_back(p.name);
  for (const auto& p : bcd_table()) n.push_back(p.name);
  std::sort(n.begin(), n.end());
  return n;
}

DriverStatus bad_value(std::string_view key, const std::string& v, std::string_view valid) {
  return driver_fail(DriverErrc::invalid_config,
                     fmt::format("option {}: '{}' is not one of {}", key, v, valid));
}

}  // namespace

std::string join_names(std::span<const std::string_view> names) {
  std::string out;
  for (auto n : names) {
    if (!out.empty()) out += ", ";
    out += n;
  }
  return out;
}

std::span<const ModbusPreset> modbus_presets() { return modbus_table(); }
std::span<const BcdPreset> bcd_presets() { return bcd_table(); }
std::span<const std::string_view> modbus_option_keys() { return kModbusKeys; }
std::span<const std::string_view> bcd_option_keys() { return kBcdKeys; }

std::vector<std::string> driver_names() {
  std::vector<std::string> out;
  for (auto n : all_names()) out.emplace_back(n);
  return out;
}

DriverResult<std::string> protocol_of(std::string_view driver) {
  for (const auto& p : modbus_table())
    if (p.name == driver) return std::string(kProtocolModbus);
  for (const auto& p : bcd_table())
    if (p.name == driver) return std::string(kProtocolBcd);
  const auto names = all_names();
  return driver_fail(DriverErrc::invalid_config,
                     fmt::format("unknown driver '{}'; valid: {}", driver, join_names(names)));
}

DriverResult<ModbusSensorConfig> resolve_modbus_sensor(const SensorOptions& o) {
  const ModbusPreset* preset = nullptr;
  for (const auto& p : modbus_table())
    if (p.name == o.driver) preset = &p;
  if (preset == nullptr) {
    const auto names = all_names();
    return driver_fail(DriverErrc::invalid_config,
                       fmt::format("sensor {}: '{}' is not a Modbus driver; valid: {}", o.id,
                                   o.driver, join_names(names)));
  }
  if (auto s = check_keys(o, kModbusKeys); !s) return unexpected(s.error());
  ModbusSensorConfig c{static_cast<std::uint8_t>(preset->default_address), preset->map};
  if (o.address != -1) {
    // Modbus over Serial Line §2.2: unicast addresses 1..247.
    if (o.address < 1 || o.address > 247)
      return driver_fail(
          DriverErrc::invalid_config,
          fmt::format("sensor {}: Modbus address {} outside 1..247", o.id, o.address));
    c.address = static_cast<std::uint8_t>(o.address);
  }
  auto& m = c.map;
  ValueField temp = m.temperature.value_or(
      ValueField{0, modbus::ValueType::int16, modbus::WordOrder::abcd, 1.0, 0.0});
  bool temp_touched = false;
  for (const auto& [k, v] : o.options) {
    if (k == "function") {
      auto n = parse_int(k, v);
      if (!n) return unexpected(n.error());
      if (*n != modbus::kReadHoldingRegisters && *n != modbus::kReadInputRegisters)
        return unexpected(bad_value(k, v, "3, 4").error());
      m.function = static_cast<std::uint8_t>(*n);
    } else if (k == "start_register" || k == "x_offset" || k == "y_offset" ||
               k == "temperature_register_offset") {
      if (k == "temperature_register_offset" && v == "none") {
        m.temperature.reset();
        continue;
      }
      auto n = parse_int(k, v);
      if (!n) return unexpected(n.error());
      if (*n < 0 || *n > 0xFFFF) return unexpected(bad_value(k, v, "0..65535").error());
      const auto u = static_cast<std::uint16_t>(*n);
      if (k == "start_register")
        m.start_register = u;
      else if (k == "x_offset")
        m.x.register_offset = u;
      else if (k == "y_offset")
        m.y.register_offset = u;
      else {
        temp.register_offset = u;
        temp_touched = true;
      }
    } else if (k == "type" || k == "temperature_type") {
      auto t = modbus::parse_value_type(v);
      if (!t) return unexpected(bad_value(k, v, "int16, uint16, int32, uint32, float32").error());
      if (k == "type")
        m.x.type = m.y.type = *t;
      else {
        temp.type = *t;
        temp_touched = true;
      }
    } else if (k == "word_order" || k == "temperature_word_order") {
      auto w = modbus::parse_word_order(v);
      if (!w) return unexpected(bad_value(k, v, "ABCD, CDAB, BADC, DCBA").error());
      if (k == "word_order")
        m.x.order = m.y.order = *w;
      else {
        temp.order = *w;
        temp_touched = true;
      }
    } else {
      auto d = parse_double(k, v);
      if (!d) return unexpected(d.error());
      if (k == "scale")
        m.x.scale = m.y.scale = *d;
      else if (k == "offset")
        m.x.offset = m.y.offset = *d;
      else if (k == "temperature_scale") {
        temp.scale = *d;
        temp_touched = true;
      } else if (k == "temperature_offset_c") {
        temp.offset = *d;
        temp_touched = true;
      } else if (k == "min_deg")
        m.min_deg = *d;
      else if (k == "max_deg")
        m.max_deg = *d;
    }
  }
  if (temp_touched && !(o.options.count("temperature_register_offset") &&
                        o.options.at("temperature_register_offset") == "none"))
    m.temperature = temp;
  if (!(m.min_deg < m.max_deg))
    return driver_fail(DriverErrc::invalid_config,
                       fmt::format("sensor {}: min_deg >= max_deg", o.id));
  if (m.x.scale == 0.0)
    return driver_fail(DriverErrc::invalid_config, fmt::format("sensor {}: scale 0", o.id));
  if (!m.checks.empty() && !modbus::plan_checks(m))
    return driver_fail(DriverErrc::invalid_config,
                       fmt::format("sensor {}: checked registers do not fit one read", o.id));
  for (const auto& b : modbus::plan_reads(m)) {
    if (b.count > modbus::kMaxReadRegisters || std::uint32_t{b.start} + b.count > 0x10000u)
      return driver_fail(DriverErrc::invalid_config,
                         fmt::format("sensor {}: register map does not fit one read", o.id));
  }
  return c;
}

DriverResult<BcdSensorConfig> resolve_bcd_sensor(const SensorOptions& o) {
  const BcdPreset* preset = nullptr;
  for (const auto& p : bcd_table())
    if (p.name == o.driver) preset = &p;
  if (preset == nullptr) {
    const auto names = all_names();
    return driver_fail(DriverErrc::invalid_config,
                       fmt::format("sensor {}: '{}' is not a BCD driver; valid: {}", o.id, o.driver,
                                   join_names(names)));
  }
  if (auto s = check_keys(o, kBcdKeys); !s) return unexpected(s.error());
  BcdSensorConfig c;
  c.framing = preset->framing;
  c.layout = *bcd::parse_layout(preset->layout);
  c.min_deg = preset->min_deg;
  c.max_deg = preset->max_deg;
  c.address = static_cast<std::uint32_t>(preset->default_address);
  for (const auto& [k, v] : o.options) {
    if (k == "header" || k == "address_width") {
      auto n = parse_int(k, v);
      if (!n) return unexpected(n.error());
      if (k == "header") {
        if (*n < 0 || *n > 0xFF) return unexpected(bad_value(k, v, "0x00..0xFF").error());
        c.framing.header = static_cast<std::uint8_t>(*n);
      } else {
        if (*n != 1 && *n != 2 && *n != 4) return unexpected(bad_value(k, v, "1, 2, 4").error());
        c.framing.address_width = static_cast<std::size_t>(*n);
      }
    } else if (k == "address_order") {
      if (v == "big_endian")
        c.framing.address_order = bcd::AddressOrder::big_endian;
      else if (v == "little_endian")
        c.framing.address_order = bcd::AddressOrder::little_endian;
      else
        return unexpected(bad_value(k, v, "big_endian, little_endian").error());
    } else if (k == "layout") {
      auto l = bcd::parse_layout(v);
      if (!l) return unexpected(bad_value(k, v, "a list like x:3:2,y:3:2,t:3:3,skip:3").error());
      c.layout = *l;
    } else {
      auto d = parse_double(k, v);
      if (!d) return unexpected(d.error());
      if (k == "min_deg")
        c.min_deg = *d;
      else
        c.max_deg = *d;
    }
  }
  if (o.address != -1) {
    const std::uint64_t limit = std::uint64_t{1} << (8 * c.framing.address_width);
    if (o.address < 0 || static_cast<std::uint64_t>(o.address) >= limit)
      return driver_fail(DriverErrc::invalid_config,
                         fmt::format("sensor {}: address {} does not fit {} byte(s)", o.id,
                                     o.address, c.framing.address_width));
    c.address = static_cast<std::uint32_t>(o.address);
  }
  if (!(c.min_deg < c.max_deg))
    return driver_fail(DriverErrc::invalid_config,
                       fmt::format("sensor {}: min_deg >= max_deg", o.id));
  return c;
}

}  // namespace plumb::drivers
