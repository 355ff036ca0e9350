// SPDX-License-Identifier: Apache-2.0
// Built-in device presets (register maps and BCD layouts from docs/devices.md) and option parsing.
#pragma once

#include <map>
#include <span>
#include <string>
#include <string_view>

#include "plumb/drivers/bcd_codec.hpp"
#include "plumb/drivers/driver.hpp"
#include "plumb/drivers/modbus_codec.hpp"

namespace plumb::drivers {

inline constexpr std::string_view kProtocolModbus = "modbus-rtu";
inline constexpr std::string_view kProtocolBcd = "bcd";

struct ModbusPreset {
  std::string_view name;
  std::string_view description;
  int default_address;
  modbus::RegisterMap map;
};

struct BcdPreset {
  std::string_view name;
  std::string_view description;
  int default_address;
  bcd::Framing framing;
  std::string_view layout;  // parse_layout syntax
  double min_deg;
  double max_deg;
};

std::span<const ModbusPreset> modbus_presets();
std::span<const BcdPreset> bcd_presets();

// A resolved Modbus sensor: preset + overrides.
struct ModbusSensorConfig {
  std::uint8_t address = 1;
  modbus::RegisterMap map;
};
DriverResult<ModbusSensorConfig> resolve_modbus_sensor(const SensorOptions& options);

struct BcdSensorConfig {
  std::uint32_t address = 0;
  bcd::Framing framing;
  bcd::ReplyLayout layout;
  double min_deg = -180.0;
  double max_deg = 180.0;
};
DriverResult<BcdSensorConfig> resolve_bcd_sensor(const SensorOptions& options);

// "a, b, c" of a list of names (for error messages).
std::string join_names(std::span<const std::string_view> names);

}  // namespace plumb::drivers
