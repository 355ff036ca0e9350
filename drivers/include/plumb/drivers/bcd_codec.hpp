// SPDX-License-Identifier: Apache-2.0
// Pure codecs of the Bewis (0x77) / RION (0x68) packed-BCD inclinometer protocol.
//
// Frame (docs/devices.md §2): HDR | LEN | ADDR (1, 2 or 4 bytes) | CMD | DATA... | CS, where
// LEN counts the bytes from LEN through CS, CS is the low 8 bits of the sum of LEN, ADDR,
// CMD and DATA, and a reply's CMD is the request's CMD | 0x80. Values are packed BCD: the
// high nibble of the first byte is the sign (0 +, 1 -), every other nibble a decimal digit,
// with a per-model decimal position (SXXX.XX, SXXX.XXXX, SXX.XXX).
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "plumb/drivers/driver.hpp"

namespace plumb::drivers::bcd {

inline constexpr std::uint8_t kHeaderBewis = 0x77;  // docs/devices.md §2
inline constexpr std::uint8_t kHeaderRion = 0x68;   // docs/devices.md §2
inline constexpr std::uint8_t kReplyBit = 0x80;     // reply CMD = request CMD | 0x80
inline constexpr std::uint8_t kCmdReadX = 0x01;     // docs/devices.md §2 "other commands"
inline constexpr std::uint8_t kCmdReadY = 0x02;
inline constexpr std::uint8_t kCmdReadXY = 0x04;      // docs/devices.md §2 table
inline constexpr std::uint8_t kCmdSetZero = 0x05;     // + 00 absolute | 01 relative
inline constexpr std::uint8_t kCmdSetBaud = 0x0B;     // + model-specific code
inline constexpr std::uint8_t kCmdAutoOutput = 0x0C;  // + rate, 00 = answer mode
inline constexpr std::uint8_t kCmdQueryZero = 0x0D;
inline constexpr std::uint8_t kCmdSetAddress = 0x0F;  // + new address
inline constexpr std::uint8_t kCmdSave = 0x0A;        // WF series

enum class AddressOrder : std::uint8_t { big_endian, little_endian };

// The framing of one device family.
struct Framing {
  std::uint8_t header = kHeaderBewis;
  std::size_t address_width = 1;  // 1, 2 or 4
  // Not stated in docs/devices.md for multi-byte addresses: configurable, big endian by default.
  AddressOrder address_order = AddressOrder::big_endian;
};

// Low 8 bits of the sum of `bytes` (LEN..DATA, header excluded).
std::uint8_t checksum(std::span<const std::uint8_t> bytes) noexcept;

// A complete frame for `command` with `data`.
std::vector<std::uint8_t> encode_frame(const Framing& framing, std::uint32_t address,
                                       std::uint8_t command, std::span<const std::uint8_t> data);

struct Frame {
  std::uint32_t address = 0;
  std::uint8_t command = 0;
  std::vector<std::uint8_t> data;
};
// Parses one complete frame (exact length). framing / checksum errors.
DriverResult<Frame> decode_frame(const Framing& framing, std::span<const std::uint8_t> bytes);

// Total frame length announced by a frame prefix (HDR LEN ...): LEN + 1, or nullopt while
// fewer than 2 bytes are known.
std::optional<std::size_t> announced_length(std::span<const std::uint8_t> prefix) noexcept;

// Packed BCD field: `bytes` bytes, sign nibble first, `decimals` digits after the point.
struct BcdField {
  std::size_t bytes = 3;
  int decimals = 2;
};
DriverResult<double> decode_bcd(std::span<const std::uint8_t> bytes, int decimals);
// Encodes value rounded to `decimals`; out_of_range when it does not fit.
DriverResult<std::vector<std::uint8_t>> encode_bcd(double value, std::size_t bytes, int decimals);

// Layout of a read-XY reply's data: fields in order, each x, y, t (temperature) or skip.
enum class FieldRole : std::uint8_t { x, y, temperature, skip };
struct LayoutField {
  FieldRole role = FieldRole::skip;
  BcdField field;
};
using ReplyLayout = std::vector<LayoutField>;
// "x:3:2,y:3:2,t:3:3,skip:3" -> layout; nullopt on a syntax error.
std::optional<ReplyLayout> parse_layout(std::string_view text);
std::string format_layout(const ReplyLayout& layout);
std::size_t layout_bytes(const ReplyLayout& layout) noexcept;

struct XyValues {
  double x_deg = 0.0;
  double y_deg = 0.0;
  std::optional<double> temperature_c;
};

// Requests. Only build_read_xy is sent in normal operation; the others exist for an explicit
// technician command (later issue) and are never sent by the drivers.
std::vector<std::uint8_t> build_read_xy(const Framing& framing, std::uint32_t address);
std::vector<std::uint8_t> build_set_zero(const Framing& framing, std::uint32_t address,
                                         bool relative);
std::vector<std::uint8_t> build_set_address(const Framing& framing, std::uint32_t address,
                                            std::uint8_t new_address);
std::vector<std::uint8_t> build_set_baud(const Framing& framing, std::uint32_t address,
                                         std::uint8_t model_baud_code);

// Decodes a read-XY reply: checks header, LEN, address, CMD echo (0x84), CS, data length and
// the digits. wrong_address when the address differs.
DriverResult<XyValues> decode_read_xy_reply(const Framing& framing, const ReplyLayout& layout,
                                            std::uint32_t address,
                                            std::span<const std::uint8_t> bytes);

}  // namespace plumb::drivers::bcd
