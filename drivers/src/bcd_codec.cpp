// SPDX-License-Identifier: Apache-2.0
// Bewis / RION packed-BCD frame codecs (docs/devices.md §2).
#include "plumb/drivers/bcd_codec.hpp"

#include <fmt/format.h>

#include <charconv>
#include <cmath>

namespace plumb::drivers::bcd {

std::uint8_t checksum(std::span<const std::uint8_t> bytes) noexcept {
  unsigned sum = 0;
  for (std::uint8_t b : bytes) sum += b;
  return static_cast<std::uint8_t>(sum & 0xFF);
}

namespace {

void append_address(std::vector<std::uint8_t>& f, const Framing& framing, std::uint32_t address) {
  for (std::size_t i = 0; i < framing.address_width; ++i) {
    const std::size_t shift = framing.address_order == AddressOrder::big_endian
                                  ? 8 * (framing.address_width - 1 - i)
                                  : 8 * i;
    f.push_back(static_cast<std::uint8_t>((address >> shift) & 0xFF));
  }
}

std::uint32_t read_address(const Framing& framing, std::span<const std::uint8_t> b) {
  std::uint32_t a = 0;
  for (std::size_t i = 0; i < framing.address_width; ++i) {
    const std::size_t shift = framing.address_order == AddressOrder::big_endian
                                  ? 8 * (framing.address_width - 1 - i)
                                  : 8 * i;
    a |= std::uint32_t{b[i]} << shift;
  }
  return a;
}

}  // namespace

std::vector<std::uint8_t> encode_frame(const Framing& framing, std::uint32_t address,
                                       std::uint8_t command, std::span<const std::uint8_t> data) {
  std::vector<std::uint8_t> f;
  f.push_back(framing.header);
  // LEN counts LEN, ADDR, CMD, DATA and CS: total length - 1 (docs/devices.md §2).
  f.push_back(static_cast<std::uint8_t>(1 + framing.address_width + 1 + data.size() + 1));
  append_address(f, framing, address);
  f.push_back(command);
  f.insert(f.end(), data.begin(), data.end());
  f.push_back(checksum(std::span(f).subspan(1)));
  return f;
}

std::optional<std::size_t> announced_length(std::span<const std::uint8_t> prefix) noexcept {
  if (prefix.size() < 2) return std::nullopt;
  return std::size_t{prefix[1]} + 1;
}

DriverResult<Frame> decode_frame(const Framing& framing, std::span<const std::uint8_t> bytes) {
  const std::size_t min_len = 1 + 1 + framing.address_width + 1 + 1;
  if (bytes.size() < min_len)
    return driver_fail(DriverErrc::framing,
                       fmt::format("frame of {} bytes is too short", bytes.size()));
  if (bytes[0] != framing.header)
    return driver_fail(DriverErrc::framing,
                       fmt::format("header {:#04x}, want {:#04x}", bytes[0], framing.header));
  if (std::size_t{bytes[1]} + 1 != bytes.size())
    return driver_fail(DriverErrc::framing, fmt::format("LEN {} does not match a {}-byte frame",
                                                        bytes[1], bytes.size()));
  const std::uint8_t cs = checksum(bytes.subspan(1, bytes.size() - 2));
  if (cs != bytes.back())
    return driver_fail(DriverErrc::checksum,
                       fmt::format("checksum {:#04x}, computed {:#04x}", bytes.back(), cs));
  Frame f;
  f.address = read_address(framing, bytes.subspan(2));
  f.command = bytes[2 + framing.address_width];
  const auto data = bytes.subspan(3 + framing.address_width, bytes.size() - min_len);
  f.data.assign(data.begin(), data.end());
  return f;
}

DriverResult<double> decode_bcd(std::span<const std::uint8_t> bytes, int decimals) {
  if (bytes.empty()) return driver_fail(DriverErrc::framing, "empty BCD field");
  const int sign_nibble = bytes[0] >> 4;
  if (sign_nibble > 1)
    return driver_fail(DriverErrc::framing, fmt::format("BCD sign nibble {}", sign_nibble));
  std::int64_t digits = 0;
  for (std::size_t i = 0; i < 2 * bytes.size(); ++i) {
    if (i == 0) continue;  // the sign nibble
    const int d = (i % 2 == 0) ? (bytes[i / 2] >> 4) : (bytes[i / 2] & 0x0F);
    if (d > 9) return driver_fail(DriverErrc::framing, fmt::format("BCD digit {:X} > 9", d));
    digits = digits * 10 + d;
  }
  const double v = static_cast<double>(digits) / std::pow(10.0, decimals);
  return sign_nibble == 1 ? -v : v;
}

DriverResult<std::vector<std::uint8_t>> encode_bcd(double value, std::size_t bytes, int decimals) {
  const std::size_t ndigits = 2 * bytes - 1;
  const double scaled = std::round(std::fabs(value) * std::pow(10.0, decimals));
  if (!(scaled < std::pow(10.0, static_cast<double>(ndigits))))
    return driver_fail(DriverErrc::out_of_range,
                       fmt::format("{} does not fit the BCD field", value));
  auto n = static_cast<std::uint64_t>(scaled);
  std::vector<std::uint8_t> out(bytes, 0);
  for (std::size_t i = 2 * bytes - 1; i >= 1; --i) {
    const auto d = static_cast<std::uint8_t>(n % 10);
    n /= 10;
    if (i % 2 == 0)
      out[i / 2] = static_cast<std::uint8_t>(out[i / 2] | (d << 4));
    else
      out[i / 2] = static_cast<std::uint8_t>(out[i / 2] | d);
  }
  // Sign nibble: 1 for negative; -0.00 encodes as +0.00.
  if (value < 0 && scaled > 0) out[0] = static_cast<std::uint8_t>(out[0] | 0x10);
  return out;
}

std::optional<ReplyLayout> parse_layout(std::string_view text) {
  ReplyLayout layout;
  while (!text.empty()) {
    const auto comma = text.find(',');
    std::string_view item = text.substr(0, comma);
    text = comma == std::string_view::npos ? std::string_view{} : text.substr(comma + 1);
    const auto c1 = item.find(':');
    if (c1 == std::string_view::npos) return std::nullopt;
    const std::string_view role = item.substr(0, c1);
    std::string_view rest = item.substr(c1 + 1);
    const auto c2 = rest.find(':');
    LayoutField f;
    if (role == "x")
      f.role = FieldRole::x;
    else if (role == "y")
      f.role = FieldRole::y;
    else if (role == "t")
      f.role = FieldRole::temperature;
    else if (role == "skip")
      f.role = FieldRole::skip;
    else
      return std::nullopt;
    const std::string_view b = rest.substr(0, c2);
    if (std::from_chars(b.data(), b.data() + b.size(), f.field.bytes).ec != std::errc{})
      return std::nullopt;
    if (f.field.bytes == 0 || f.field.bytes > 8) return std::nullopt;
    if (c2 != std::string_view::npos) {
      const std::string_view d = rest.substr(c2 + 1);
      if (std::from_chars(d.data(), d.data() + d.size(), f.field.decimals).ec != std::errc{})
        return std::nullopt;
      if (f.field.decimals < 0 ||
          static_cast<std::size_t>(f.field.decimals) > 2 * f.field.bytes - 1)
        return std::nullopt;
    } else if (f.role != FieldRole::skip) {
      return std::nullopt;
    }
    layout.push_back(f);
  }
  if (layout.empty()) return std::nullopt;
  return layout;
}

std::string format_layout(const ReplyLayout& layout) {
  std::string out;
  for (const auto& f : layout) {
    if (!out.empty()) out += ',';
    switch (f.role) {
      case FieldRole::x:
        out += fmt::format("x:{}:{}", f.field.bytes, f.field.decimals);
        break;
      case FieldRole::y:
        out += fmt::format("y:{}:{}", f.field.bytes, f.field.decimals);
        break;
      case FieldRole::temperature:
        out += fmt::format("t:{}:{}", f.field.bytes, f.field.decimals);
        break;
      case FieldRole::skip:
        out += fmt::format("skip:{}", f.field.bytes);
        break;
    }
  }
  return out;
}

std::size_t layout_bytes(const ReplyLayout& layout) noexcept {
  std::size_t n = 0;
  for (const auto& f : layout) n += f.field.bytes;
  return n;
}

std::vector<std::uint8_t> build_read_xy(const Framing& framing, std::uint32_t address) {
  return encode_frame(framing, address, kCmdReadXY, {});
}

std::vector<std::uint8_t> build_set_zero(const Framing& framing, std::uint32_t address,
                                         bool relative) {
  const std::uint8_t mode = relative ? 0x01 : 0x00;  // docs/devices.md §2: 00 absolute, 01 relative
  return encode_frame(framing, address, kCmdSetZero, std::span(&mode, 1));
}

std::vector<std::uint8_t> build_set_address(const Framing& framing, std::uint32_t address,
                                            std::uint8_t new_address) {
  return encode_frame(framing, address, kCmdSetAddress, std::span(&new_address, 1));
}

std::vector<std::uint8_t> build_set_baud(const Framing& framing, std::uint32_t address,
                                         std::uint8_t model_baud_code) {
  return encode_frame(framing, address, kCmdSetBaud, std::span(&model_baud_code, 1));
}

DriverResult<XyValues> decode_read_xy_reply(const Framing& framing, const ReplyLayout& layout,
                                            std::uint32_t address,
                                            std::span<const std::uint8_t> bytes) {
  const std::size_t want = 1 + 1 + framing.address_width + 1 + layout_bytes(layout) + 1;
  if (bytes.size() != want)
    return driver_fail(DriverErrc::framing,
                       fmt::format("reply of {} bytes, want {}", bytes.size(), want));
  auto frame = decode_frame(framing, bytes);
  if (!frame) return unexpected(frame.error());
  if (frame->address != address)
    return driver_fail(DriverErrc::wrong_address,
                       fmt::format("reply from address {}, asked {}", frame->address, address));
  if (frame->command != (kCmdReadXY | kReplyBit))
    return driver_fail(DriverErrc::framing, fmt::format("reply command {:#04x}, want {:#04x}",
                                                        frame->command, kCmdReadXY | kReplyBit));
  XyValues out;
  std::size_t pos = 0;
  const std::span<const std::uint8_t> data(frame->data);
  for (const auto& f : layout) {
    const auto field = data.subspan(pos, f.field.bytes);
    pos += f.field.bytes;
    if (f.role == FieldRole::skip) continue;
    auto v = decode_bcd(field, f.field.decimals);
    if (!v) return unexpected(v.error());
    if (f.role == FieldRole::x)
      out.x_deg = *v;
    else if (f.role == FieldRole::y)
      out.y_deg = *v;
    else
      out.temperature_c = *v;
  }
  return out;
}

}  // namespace plumb::drivers::bcd
