// SPDX-License-Identifier: Apache-2.0
// The simulated devices' own protocol encoders (independent of plumb::drivers' codecs, so
// that a codec bug cannot hide itself by being on both ends of the pty).
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "plumb/sim/scenario.hpp"

namespace plumb::sim {

enum class Family : std::uint8_t { modbus, bcd };

struct BcdSimField {
  char role;  // 'x', 'y', 't' or '0' (zero filler)
  std::size_t bytes;
  int decimals;
};

// What a preset is on the wire (docs/devices.md §1, §2).
struct DeviceProfile {
  std::string name;
  Family family = Family::modbus;
  int default_address = 1;
  double noise_class_deg = 0.01;
  // BCD only
  std::uint8_t header = 0;
  std::size_t address_width = 1;
  std::vector<BcdSimField> fields;
};

std::optional<DeviceProfile> find_profile(const std::string& preset);
std::vector<std::string> profile_names();

// CRC-16/MODBUS (Modbus over Serial Line v1.02 §6.2.2), written here a second time on purpose.
std::uint16_t sim_crc16(std::span<const std::uint8_t> bytes) noexcept;
void sim_append_crc(std::vector<std::uint8_t>& frame);
// Packed BCD, sign nibble first (docs/devices.md §2); clamps to the largest value that fits.
std::vector<std::uint8_t> sim_encode_bcd(double value, std::size_t bytes, int decimals);
std::uint8_t sim_sum8(std::span<const std::uint8_t> bytes) noexcept;

// The values a device holds at one instant (after noise, before quantisation).
struct DeviceValues {
  double x_deg = 0.0;
  double y_deg = 0.0;
  double temperature_c = 0.0;
  int jingyan_mode = 1;  // SensorSpec::jingyan_mode / jingyan_unit at this instant
  int jingyan_unit = 0;
};

// The reply of a simulated Modbus device to a read request (function, start, count);
// an exception reply for an unsupported function or address. Address is the reply's.
std::vector<std::uint8_t> modbus_reply(const SensorSpec& spec, std::uint8_t address,
                                       std::uint8_t function, std::uint16_t start,
                                       std::uint16_t count, const DeviceValues& v);

// The reply of a simulated BCD device to command `cmd` (0x04 read XY; 0x05/0x0B/0x0C/0x0D/
// 0x0F answered with an "ok" byte), with `address` in the reply.
std::vector<std::uint8_t> bcd_reply(const DeviceProfile& p, std::uint32_t address, std::uint8_t cmd,
                                    const DeviceValues& v);

}  // namespace plumb::sim
