// SPDX-License-Identifier: Apache-2.0
// Modbus RTU frame and register-map codecs (see modbus_codec.hpp for the spec sections).
#include "plumb/drivers/modbus_codec.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <bit>
#include <cmath>

#include "plumb/enum_names.hpp"

namespace plumb::drivers::modbus {
namespace {

std::uint8_t hi(std::uint16_t v) { return static_cast<std::uint8_t>(v >> 8); }
std::uint8_t lo(std::uint16_t v) { return static_cast<std::uint8_t>(v & 0xFF); }
std::uint16_t word(std::uint8_t h, std::uint8_t l) {
  return static_cast<std::uint16_t>((h << 8) | l);
}

void append_crc(std::vector<std::uint8_t>& frame) {
  const std::uint16_t crc = crc16(frame);
  frame.push_back(lo(crc));  // Serial Line §2.5.1.2: CRC low byte first
  frame.push_back(hi(crc));
}

bool crc_ok(std::span<const std::uint8_t> frame) {
  if (frame.size() < 3) return false;
  const std::uint16_t got = word(frame[frame.size() - 1], frame[frame.size() - 2]);
  return crc16(frame.first(frame.size() - 2)) == got;
}

std::uint16_t swap_bytes(std::uint16_t v) {
  return static_cast<std::uint16_t>((v << 8) | (v >> 8));
}

}  // namespace

std::uint16_t crc16(std::span<const std::uint8_t> bytes) noexcept {
  std::uint16_t crc = 0xFFFF;  // Serial Line §6.2.2
  for (std::uint8_t b : bytes) {
    crc ^= b;
    for (int i = 0; i < 8; ++i) {
      const bool lsb = (crc & 1u) != 0;
      crc = static_cast<std::uint16_t>(crc >> 1);
      if (lsb) crc ^= 0xA001;
    }
  }
  return crc;
}

std::vector<std::uint8_t> encode_read_request(std::uint8_t address, std::uint8_t function,
                                              std::uint16_t start, std::uint16_t count) {
  std::vector<std::uint8_t> f{address, function, hi(start), lo(start), hi(count), lo(count)};
  append_crc(f);
  return f;
}

DriverResult<ReadRequest> decode_read_request(std::span<const std::uint8_t> frame) {
  if (frame.size() != 8)
    return driver_fail(DriverErrc::framing,
                       fmt::format("request of {} bytes, want 8", frame.size()));
  if (!crc_ok(frame)) return driver_fail(DriverErrc::checksum, "request CRC mismatch");
  return ReadRequest{frame[0], frame[1], word(frame[2], frame[3]), word(frame[4], frame[5])};
}

std::vector<std::uint8_t> encode_read_response(std::uint8_t address, std::uint8_t function,
                                               std::span<const std::uint16_t> registers) {
  std::vector<std::uint8_t> f{address, function, static_cast<std::uint8_t>(2 * registers.size())};
  for (std::uint16_t r : registers) {
    f.push_back(hi(r));
    f.push_back(lo(r));
  }
  append_crc(f);
  return f;
}

std::vector<std::uint8_t> encode_exception(std::uint8_t address, std::uint8_t function,
                                           std::uint8_t code) {
  std::vector<std::uint8_t> f{address, static_cast<std::uint8_t>(function | kExceptionBit), code};
  append_crc(f);
  return f;
}

DriverResult<std::vector<std::uint16_t>> decode_read_response(std::span<const std::uint8_t> frame,
                                                              std::uint8_t address,
                                                              std::uint8_t function,
                                                              std::uint16_t count) {
  if (frame.size() < 5)
    return driver_fail(DriverErrc::framing,
                       fmt::format("reply of {} bytes is too short", frame.size()));
  if (frame[1] == (function | kExceptionBit)) {
    if (frame.size() != 5)
      return driver_fail(DriverErrc::framing, "exception reply is not 5 bytes");
    if (!crc_ok(frame)) return driver_fail(DriverErrc::checksum, "exception reply CRC mismatch");
    if (frame[0] != address)
      return driver_fail(DriverErrc::wrong_address,
                         fmt::format("exception from slave {}, asked {}", frame[0], address));
    return driver_fail(DriverErrc::modbus_exception,
                       fmt::format("Modbus exception {} from slave {}", frame[2], address),
                       frame[2]);
  }
  const std::size_t want = 5u + 2u * count;
  if (frame.size() != want)
    return driver_fail(DriverErrc::framing,
                       fmt::format("reply of {} bytes, want {}", frame.size(), want));
  if (!crc_ok(frame)) return driver_fail(DriverErrc::checksum, "reply CRC mismatch");
  if (frame[0] != address)
    return driver_fail(DriverErrc::wrong_address,
                       fmt::format("reply from slave {}, asked {}", frame[0], address));
  if (frame[1] != function)
    return driver_fail(DriverErrc::framing,
                       fmt::format("reply function {:#04x}, asked {:#04x}", frame[1], function));
  if (frame[2] != 2 * count)
    return driver_fail(DriverErrc::framing,
                       fmt::format("byte count {}, want {}", frame[2], 2 * count));
  std::vector<std::uint16_t> regs(count);
  for (std::size_t i = 0; i < count; ++i) regs[i] = word(frame[3 + 2 * i], frame[4 + 2 * i]);
  return regs;
}

constexpr EnumName<ValueType> kValueTypeNames[] = {
    {ValueType::int16, "int16"},   {ValueType::uint16, "uint16"},   {ValueType::int32, "int32"},
    {ValueType::uint32, "uint32"}, {ValueType::float32, "float32"},
};

std::optional<ValueType> parse_value_type(std::string_view t) {
  return from_name(kValueTypeNames, t);
}

std::optional<WordOrder> parse_word_order(std::string_view t) {
  if (t == "ABCD" || t == "abcd") return WordOrder::abcd;
  if (t == "CDAB" || t == "cdab") return WordOrder::cdab;
  if (t == "BADC" || t == "badc") return WordOrder::badc;
  if (t == "DCBA" || t == "dcba") return WordOrder::dcba;
  return std::nullopt;
}

std::string_view to_string(ValueType t) noexcept { return name_of(kValueTypeNames, t, "?"); }

constexpr EnumName<WordOrder> kWordOrderNames[] = {
    {WordOrder::abcd, "ABCD"},
    {WordOrder::cdab, "CDAB"},
    {WordOrder::badc, "BADC"},
    {WordOrder::dcba, "DCBA"},
};

std::string_view to_string(WordOrder o) noexcept { return name_of(kWordOrderNames, o, "?"); }

std::size_t register_width(ValueType t) noexcept {
  return (t == ValueType::int16 || t == ValueType::uint16) ? 1 : 2;
}

namespace {

// Reassembles A B C D (A most significant) from the registers as they arrived.
std::uint32_t assemble32(WordOrder o, std::uint16_t r0, std::uint16_t r1) {
  switch (o) {
    case WordOrder::abcd:
      return (std::uint32_t{r0} << 16) | r1;
    case WordOrder::cdab:
      return (std::uint32_t{r1} << 16) | r0;
    case WordOrder::badc:
      return (std::uint32_t{swap_bytes(r0)} << 16) | swap_bytes(r1);
    case WordOrder::dcba:
      return (std::uint32_t{swap_bytes(r1)} << 16) | swap_bytes(r0);
  }
  return 0;
}

void split32(WordOrder o, std::uint32_t v, std::uint16_t& r0, std::uint16_t& r1) {
  const auto ab = static_cast<std::uint16_t>(v >> 16);
  const auto cd = static_cast<std::uint16_t>(v & 0xFFFF);
  switch (o) {
    case WordOrder::abcd:
      r0 = ab;
      r1 = cd;
      return;
    case WordOrder::cdab:
      r0 = cd;
      r1 = ab;
      return;
    case WordOrder::badc:
      r0 = swap_bytes(ab);
      r1 = swap_bytes(cd);
      return;
    case WordOrder::dcba:
      r0 = swap_bytes(cd);
      r1 = swap_bytes(ab);
      return;
  }
}

std::uint16_t order16(WordOrder o, std::uint16_t r) {
  return (o == WordOrder::badc || o == WordOrder::dcba) ? swap_bytes(r) : r;
}

}  // namespace

DriverResult<double> decode_field(const ValueField& field, std::span<const std::uint16_t> regs) {
  const std::size_t width = register_width(field.type);
  if (regs.size() < width)
    return driver_fail(DriverErrc::framing, "too few registers for the field");
  double raw = 0.0;
  switch (field.type) {
    case ValueType::int16:
      raw = static_cast<std::int16_t>(order16(field.order, regs[0]));
      break;
    case ValueType::uint16:
      raw = order16(field.order, regs[0]);
      break;
    case ValueType::int32:
      raw = static_cast<std::int32_t>(assemble32(field.order, regs[0], regs[1]));
      break;
    case ValueType::uint32:
      raw = assemble32(field.order, regs[0], regs[1]);
      break;
    case ValueType::float32:
      raw = static_cast<double>(std::bit_cast<float>(assemble32(field.order, regs[0], regs[1])));
      break;
  }
  return raw * field.scale + field.offset;
}

std::vector<std::uint16_t> encode_field(const ValueField& field, double value) {
  const double raw = (value - field.offset) / field.scale;
  std::uint16_t r0 = 0;
  std::uint16_t r1 = 0;
  switch (field.type) {
    case ValueType::int16:
      return {order16(field.order,
                      static_cast<std::uint16_t>(static_cast<std::int16_t>(std::lround(raw))))};
    case ValueType::uint16:
      return {order16(field.order, static_cast<std::uint16_t>(std::lround(raw)))};
    case ValueType::int32:
      split32(field.order, static_cast<std::uint32_t>(static_cast<std::int32_t>(std::llround(raw))),
              r0, r1);
      return {r0, r1};
    case ValueType::uint32:
      split32(field.order, static_cast<std::uint32_t>(std::llround(raw)), r0, r1);
      return {r0, r1};
    case ValueType::float32:
      split32(field.order, std::bit_cast<std::uint32_t>(static_cast<float>(raw)), r0, r1);
      return {r0, r1};
  }
  return {};
}

namespace {
void extend(std::uint32_t& lo_reg, std::uint32_t& end_reg, std::uint32_t start,
            const ValueField& f) {
  const std::uint32_t a = start + f.register_offset;
  const std::uint32_t b = a + static_cast<std::uint32_t>(register_width(f.type));
  if (a < lo_reg) lo_reg = a;
  if (b > end_reg) end_reg = b;
}
}  // namespace

std::vector<ReadBlock> plan_reads(const RegisterMap& map) {
  std::uint32_t a = 0xFFFFFFFF;
  std::uint32_t b = 0;
  extend(a, b, map.start_register, map.x);
  extend(a, b, map.start_register, map.y);
  if (map.temperature) {
    std::uint32_t ta = a;
    std::uint32_t tb = b;
    extend(ta, tb, map.start_register, *map.temperature);
    if (tb - ta <= kMaxReadRegisters)
      return {{static_cast<std::uint16_t>(ta), static_cast<std::uint16_t>(tb - ta)}};
    std::uint32_t xa = 0xFFFFFFFF;
    std::uint32_t xb = 0;
    extend(xa, xb, map.start_register, *map.temperature);
    return {{static_cast<std::uint16_t>(a), static_cast<std::uint16_t>(b - a)},
            {static_cast<std::uint16_t>(xa), static_cast<std::uint16_t>(xb - xa)}};
  }
  return {{static_cast<std::uint16_t>(a), static_cast<std::uint16_t>(b - a)}};
}

namespace {
DriverResult<double> field_at(const ValueField& f, std::uint16_t map_start,
                              std::uint16_t block_start, std::span<const std::uint16_t> regs) {
  const long index = long{map_start} + f.register_offset - block_start;
  if (index < 0 || static_cast<std::size_t>(index) + register_width(f.type) > regs.size())
    return driver_fail(DriverErrc::framing, "field outside the registers read");
  return decode_field(f, regs.subspan(static_cast<std::size_t>(index)));
}
}  // namespace

DriverResult<DecodedAxes> decode_axes(const RegisterMap& map, std::uint16_t block_start,
                                      std::span<const std::uint16_t> regs) {
  auto x = field_at(map.x, map.start_register, block_start, regs);
  if (!x) return unexpected(x.error());
  auto y = field_at(map.y, map.start_register, block_start, regs);
  if (!y) return unexpected(y.error());
  DecodedAxes out{*x, *y, std::nullopt};
  if (map.temperature) {
    auto t = field_at(*map.temperature, map.start_register, block_start, regs);
    if (!t) return unexpected(t.error());
    if (!std::isfinite(*t))
      return driver_fail(DriverErrc::out_of_range, "temperature is not finite");
    out.temperature_c = *t;
  }
  for (double v : {out.x_deg, out.y_deg}) {
    if (!std::isfinite(v)) return driver_fail(DriverErrc::out_of_range, "angle is not finite");
    if (v < map.min_deg || v > map.max_deg)
      return driver_fail(DriverErrc::out_of_range, fmt::format("angle {} deg outside [{}, {}] deg",
                                                               v, map.min_deg, map.max_deg));
  }
  return out;
}

std::optional<ReadBlock> plan_checks(const RegisterMap& map) {
  if (map.checks.empty()) return std::nullopt;
  std::uint32_t a = 0xFFFFFFFF;
  std::uint32_t b = 0;
  for (const auto& c : map.checks) {
    a = std::min<std::uint32_t>(a, c.reg);
    b = std::max<std::uint32_t>(b, std::uint32_t{c.reg} + 1);
  }
  if (b - a > kMaxReadRegisters) return std::nullopt;
  return ReadBlock{static_cast<std::uint16_t>(a), static_cast<std::uint16_t>(b - a)};
}

namespace {
std::string describe(const RegisterCheck& c, std::uint16_t v) {
  for (const auto& n : c.values)
    if (n.value == v) return fmt::format("{} ({})", v, n.meaning);
  return fmt::format("{} (undocumented)", v);
}
}  // namespace

DriverStatus verify_checks(const RegisterMap& map, std::uint16_t block_start,
                           std::span<const std::uint16_t> regs) {
  std::string wrong;
  for (const auto& c : map.checks) {
    const long index = long{c.reg} - block_start;
    if (index < 0 || static_cast<std::size_t>(index) >= regs.size())
      return driver_fail(DriverErrc::framing, "checked register outside the registers read");
    const std::uint16_t v = regs[static_cast<std::size_t>(index)];
    if (v == c.expected) continue;
    if (!wrong.empty()) wrong += "; ";
    wrong += fmt::format("register {:#06x} ({}) = {}, expected {}", c.reg, c.name, describe(c, v),
                         describe(c, c.expected));
  }
  if (wrong.empty()) return {};
  return driver_fail(DriverErrc::device_setup,
                     fmt::format("{}: the device is not set up as the driver reads it, its axes "
                                 "are not read; set the device up (docs/devices.md)",
                                 wrong));
}

}  // namespace plumb::drivers::modbus
