// SPDX-License-Identifier: Apache-2.0
// Pure Modbus RTU codecs: CRC-16, read requests/responses, exceptions, register-map decoding.
//
// References: Modbus over Serial Line v1.02 (§2.5.1.2 CRC, §2.5.1 RTU framing) and Modbus
// Application Protocol v1.1b3 (§6.3 read holding registers 0x03, §6.4 read input
// registers 0x04, §7 exception responses). The live driver uses libmodbus; these functions
// serve the register-map decoding, the replay tests and the test frames.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "plumb/drivers/driver.hpp"

namespace plumb::drivers::modbus {

inline constexpr std::uint8_t kReadHoldingRegisters = 0x03;  // MB App Protocol §6.3
inline constexpr std::uint8_t kReadInputRegisters = 0x04;    // MB App Protocol §6.4
inline constexpr std::uint8_t kExceptionBit = 0x80;          // MB App Protocol §7
inline constexpr std::size_t kMaxReadRegisters = 125;        // MB App Protocol §6.3
inline constexpr std::size_t kMaxAduBytes = 256;             // MB over Serial Line §2.5.1

// CRC-16/MODBUS (poly 0xA001 reflected, init 0xFFFF), Serial Line §6.2.2; sent low byte first.
std::uint16_t crc16(std::span<const std::uint8_t> bytes) noexcept;

// Read request: addr fn start_hi start_lo count_hi count_lo crc_lo crc_hi (8 bytes).
std::vector<std::uint8_t> encode_read_request(std::uint8_t address, std::uint8_t function,
                                              std::uint16_t start, std::uint16_t count);

struct ReadRequest {
  std::uint8_t address = 0;
  std::uint8_t function = 0;
  std::uint16_t start = 0;
  std::uint16_t count = 0;
};
DriverResult<ReadRequest> decode_read_request(std::span<const std::uint8_t> frame);

// Read response: addr fn byte_count data... crc (5 + 2N bytes).
std::vector<std::uint8_t> encode_read_response(std::uint8_t address, std::uint8_t function,
                                               std::span<const std::uint16_t> registers);
// Exception response: addr fn|0x80 code crc (5 bytes).
std::vector<std::uint8_t> encode_exception(std::uint8_t address, std::uint8_t function,
                                           std::uint8_t code);

// Decodes a response to a read of `count` registers from `address` with `function`.
// Errors: framing (short/long/byte count), checksum, wrong_address, modbus_exception.
DriverResult<std::vector<std::uint16_t>> decode_read_response(std::span<const std::uint8_t> frame,
                                                              std::uint8_t address,
                                                              std::uint8_t function,
                                                              std::uint16_t count);

// ---- register maps (docs/devices.md §1: types int16/uint16/int32/uint32/float32, 4 orders) ----

enum class ValueType : std::uint8_t { int16, uint16, int32, uint32, float32 };
// Byte order of the 32-bit value A B C D (A most significant) across two registers as
// they arrive: ABCD = big endian, CDAB = word swap, BADC = byte swap, DCBA = both. For
// 16-bit types only the byte swap matters (BADC/DCBA swap the two bytes of the register).
enum class WordOrder : std::uint8_t { abcd, cdab, badc, dcba };

std::optional<ValueType> parse_value_type(std::string_view text);
std::optional<WordOrder> parse_word_order(std::string_view text);
std::string_view to_string(ValueType t) noexcept;
std::string_view to_string(WordOrder o) noexcept;
std::size_t register_width(ValueType t) noexcept;  // 1 or 2

// value = raw * scale + offset.
struct ValueField {
  std::uint16_t register_offset = 0;  // from RegisterMap::start_register
  ValueType type = ValueType::int16;
  WordOrder order = WordOrder::abcd;
  double scale = 1.0;
  double offset = 0.0;
};

// A setting register the device must hold a given value in for its axes to mean what the map
// says (a tilt mode, a unit). Read with the map's function before the first reading after
// the port opens and after a failed poll (docs/devices.md, "Mode and unit registers").
struct ValueName {
  std::uint16_t value = 0;
  std::string_view meaning;  // "dual axis", "deg"
};
struct RegisterCheck {
  std::uint16_t reg = 0;          // absolute register address
  std::uint16_t expected = 0;     // the value the map needs
  std::string_view name;          // "tilt mode"
  std::vector<ValueName> values;  // known values and their meaning, for messages
};

struct RegisterMap {
  std::uint8_t function = kReadHoldingRegisters;
  std::uint16_t start_register = 0;
  ValueField x;
  ValueField y;
  std::optional<ValueField> temperature;
  double min_deg = -180.0;  // the device's measuring range; outside it: out_of_range
  double max_deg = 180.0;
  std::vector<RegisterCheck> checks;  // empty: nothing to check
};

// Raw value of one field out of registers (regs[0] is register field.register_offset).
DriverResult<double> decode_field(const ValueField& field, std::span<const std::uint16_t> regs);
// The registers that carry `value` for a field (inverse of decode_field, rounding to the
// nearest count); used by the simulator tests and the goldens.
std::vector<std::uint16_t> encode_field(const ValueField& field, double value);

// One contiguous read covering a set of fields.
struct ReadBlock {
  std::uint16_t start = 0;
  std::uint16_t count = 0;
};
// The reads a map needs: one if every field fits in 125 registers, else axes + temperature.
std::vector<ReadBlock> plan_reads(const RegisterMap& map);

// The one read covering every checked register, or nothing when the map has no checks (or
// they do not fit one read: resolve_modbus_sensor refuses such a map).
std::optional<ReadBlock> plan_checks(const RegisterMap& map);
// device_setup when a checked register read at `block_start` holds another value than the
// map needs; the message names every such register, its value and meaning, and the value
// expected. framing when the registers do not cover the checks.
DriverStatus verify_checks(const RegisterMap& map, std::uint16_t block_start,
                           std::span<const std::uint16_t> regs);

struct DecodedAxes {
  double x_deg = 0.0;
  double y_deg = 0.0;
  std::optional<double> temperature_c;
};
// Decodes the fields of `map` from registers read at `block_start` (covering all fields).
// out_of_range when an angle leaves [min_deg, max_deg] or any value is not finite.
DriverResult<DecodedAxes> decode_axes(const RegisterMap& map, std::uint16_t block_start,
                                      std::span<const std::uint16_t> regs);

}  // namespace plumb::drivers::modbus
