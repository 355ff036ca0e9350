// SPDX-License-Identifier: Apache-2.0
// Simulated device profiles and their reply encoders (docs/devices.md §1 Modbus maps, §2 BCD).
#include "plumb/sim/devices.hpp"

#include <algorithm>
#include <bit>
#include <cmath>

namespace plumb::sim {

std::optional<DeviceProfile> find_profile(const std::string& preset) {
  // docs/devices.md §1: WitMotion default slave 0x50; JingYan example slave 1.
  if (preset == "witmotion-wt901c-485")
    return DeviceProfile{preset, Family::modbus, 0x50, 0.01, 0, 0, {}};
  if (preset == "jingyan-tll90s") return DeviceProfile{preset, Family::modbus, 1, 0.001, 0, 0, {}};
  if (preset == "modbus-generic") return DeviceProfile{preset, Family::modbus, 1, 0.01, 0, 0, {}};
  // docs/devices.md §2 table; the examples use address 0.
  if (preset == "bewis-lis344")
    return DeviceProfile{
        preset, Family::bcd, 0, 0.01, 0x77, 1, {{'x', 3, 2}, {'y', 3, 2}, {'0', 3, 0}}};
  if (preset == "bewis-bwm826")
    return DeviceProfile{
        preset, Family::bcd, 0, 0.001, 0x77, 2, {{'x', 4, 4}, {'y', 4, 4}, {'0', 4, 0}}};
  if (preset == "rion-sca126t")
    return DeviceProfile{
        preset, Family::bcd, 0, 0.01, 0x68, 1, {{'x', 3, 2}, {'y', 3, 2}, {'t', 3, 3}}};
  return std::nullopt;
}

std::vector<std::string> profile_names() {
  return {"bewis-bwm826",   "bewis-lis344", "jingyan-tll90s",
          "modbus-generic", "rion-sca126t", "witmotion-wt901c-485"};
}

std::uint16_t sim_crc16(std::span<const std::uint8_t> bytes) noexcept {
  std::uint16_t crc = 0xFFFF;
  for (auto b : bytes) {
    crc = static_cast<std::uint16_t>(crc ^ b);
    for (int i = 0; i < 8; ++i)
      crc = (crc & 1u) ? static_cast<std::uint16_t>((crc >> 1) ^ 0xA001)
                       : static_cast<std::uint16_t>(crc >> 1);
  }
  return crc;
}

void sim_append_crc(std::vector<std::uint8_t>& f) {
  const auto c = sim_crc16(f);
  f.push_back(static_cast<std::uint8_t>(c & 0xFF));
  f.push_back(static_cast<std::uint8_t>(c >> 8));
}

std::uint8_t sim_sum8(std::span<const std::uint8_t> bytes) noexcept {
  unsigned s = 0;
  for (auto b : bytes) s += b;
  return static_cast<std::uint8_t>(s);
}

std::vector<std::uint8_t> sim_encode_bcd(double value, std::size_t bytes, int decimals) {
  const std::size_t nd = 2 * bytes - 1;
  const double maxv = std::pow(10.0, static_cast<double>(nd)) - 1;
  double scaled = std::round(std::fabs(value) * std::pow(10.0, decimals));
  scaled = std::min(scaled, maxv);
  auto n = static_cast<std::uint64_t>(scaled);
  std::vector<std::uint8_t> digits(nd);
  for (std::size_t i = nd; i-- > 0;) {
    digits[i] = static_cast<std::uint8_t>(n % 10);
    n /= 10;
  }
  std::vector<std::uint8_t> out(bytes);
  out[0] = static_cast<std::uint8_t>(((value < 0 && scaled > 0) ? 0x10 : 0x00) | digits[0]);
  for (std::size_t b = 1; b < bytes; ++b)
    out[b] = static_cast<std::uint8_t>((digits[2 * b - 1] << 4) | digits[2 * b]);
  return out;
}

namespace {

std::uint16_t clamp_i16(double raw) {
  const double r = std::clamp(std::round(raw), -32768.0, 32767.0);
  return static_cast<std::uint16_t>(static_cast<std::int16_t>(r));
}

std::uint32_t clamp_i32(double raw) {
  const double r = std::clamp(std::round(raw), -2147483648.0, 2147483647.0);
  return static_cast<std::uint32_t>(static_cast<std::int32_t>(r));
}

std::uint16_t bswap(std::uint16_t v) { return static_cast<std::uint16_t>((v << 8) | (v >> 8)); }

// Registers (0..0x7F) of a WitMotion WT901C-485 (docs/devices.md §1).
std::uint16_t witmotion_register(std::uint16_t reg, const DeviceValues& v) {
  switch (reg) {
    case 0x3D:
      return clamp_i16(v.x_deg / 180.0 * 32768.0);  // roll
    case 0x3E:
      return clamp_i16(v.y_deg / 180.0 * 32768.0);  // pitch
    case 0x3F:
      return 0;  // yaw (not simulated)
    case 0x40:
      return clamp_i16(v.temperature_c * 100.0);  // 0.01 degC
    case 0x1A:
      return 0x50;  // address register
    default:
      return 0;
  }
}

// Registers of a JingYan TLL90S (docs/devices.md §1).
std::uint16_t jingyan_register(std::uint16_t reg, const DeviceValues& v) {
  const std::uint32_t x = clamp_i32(v.x_deg * 1000.0);
  const std::uint32_t y = clamp_i32(v.y_deg * 1000.0);
  switch (reg) {
    case 0x64:
      return static_cast<std::uint16_t>(v.jingyan_mode);  // 0 single, 1 dual axis
    case 0x65:
      return static_cast<std::uint16_t>(v.jingyan_unit);  // 0 deg, 1 mm/m, 2 slope
    case 0x66:
      return static_cast<std::uint16_t>(x >> 16);
    case 0x67:
      return static_cast<std::uint16_t>(x & 0xFFFF);
    case 0x68:
      return static_cast<std::uint16_t>(y >> 16);
    case 0x69:
      return static_cast<std::uint16_t>(y & 0xFFFF);
    default:
      return 0;
  }
}

// Two registers of a 32-bit value in a word/byte order (A most significant).
void put32(std::uint32_t v, const std::string& order, std::uint16_t& r0, std::uint16_t& r1) {
  const auto ab = static_cast<std::uint16_t>(v >> 16);
  const auto cd = static_cast<std::uint16_t>(v & 0xFFFF);
  if (order == "CDAB") {
    r0 = cd;
    r1 = ab;
  } else if (order == "BADC") {
    r0 = bswap(ab);
    r1 = bswap(cd);
  } else if (order == "DCBA") {
    r0 = bswap(cd);
    r1 = bswap(ab);
  } else {
    r0 = ab;
    r1 = cd;
  }
}

// The generic device: x at start, y after it, in the configured type, order and scale.
std::vector<std::uint16_t> generic_registers(const SensorSpec& s, const DeviceValues& v) {
  const bool wide =
      s.generic_type == "int32" || s.generic_type == "uint32" || s.generic_type == "float32";
  std::vector<std::uint16_t> regs;
  for (double val : {v.x_deg, v.y_deg}) {
    const double raw = val / s.generic_scale;
    if (!wide) {
      std::uint16_t r = s.generic_type == "uint16"
                            ? static_cast<std::uint16_t>(std::clamp(std::round(raw), 0.0, 65535.0))
                            : clamp_i16(raw);
      if (s.generic_word_order == "BADC" || s.generic_word_order == "DCBA") r = bswap(r);
      regs.push_back(r);
    } else {
      std::uint32_t bits = 0;
      if (s.generic_type == "float32")
        bits = std::bit_cast<std::uint32_t>(static_cast<float>(raw));
      else if (s.generic_type == "uint32")
        bits = static_cast<std::uint32_t>(std::clamp(std::round(raw), 0.0, 4294967295.0));
      else
        bits = clamp_i32(raw);
      std::uint16_t r0 = 0;
      std::uint16_t r1 = 0;
      put32(bits, s.generic_word_order, r0, r1);
      regs.push_back(r0);
      regs.push_back(r1);
    }
  }
  return regs;
}

std::vector<std::uint8_t> exception(std::uint8_t address, std::uint8_t function,
                                    std::uint8_t code) {
  std::vector<std::uint8_t> f{address, static_cast<std::uint8_t>(function | 0x80), code};
  sim_append_crc(f);
  return f;
}

}  // namespace

std::vector<std::uint8_t> modbus_reply(const SensorSpec& spec, std::uint8_t address,
                                       std::uint8_t function, std::uint16_t start,
                                       std::uint16_t count, const DeviceValues& v) {
  // MB App Protocol §7: 01 illegal function, 02 illegal data address, 03 illegal data value.
  const bool generic = spec.preset == "modbus-generic";
  const int fn = generic ? spec.generic_function : 0x03;
  if (function != fn) return exception(address, function, 0x01);
  if (count == 0 || count > 125) return exception(address, function, 0x03);
  std::vector<std::uint16_t> regs;
  if (generic) {
    const auto g = generic_registers(spec, v);
    const int first = spec.generic_start_register;
    if (start < first || start + count > first + static_cast<int>(g.size()))
      return exception(address, function, 0x02);
    regs.assign(g.begin() + (start - first), g.begin() + (start - first) + count);
  } else {
    if (start + count > 0x80) return exception(address, function, 0x02);
    for (std::uint16_t r = start; r < start + count; ++r)
      regs.push_back(spec.preset == "jingyan-tll90s" ? jingyan_register(r, v)
                                                     : witmotion_register(r, v));
  }
  std::vector<std::uint8_t> f{address, function, static_cast<std::uint8_t>(2 * regs.size())};
  for (auto r : regs) {
    f.push_back(static_cast<std::uint8_t>(r >> 8));
    f.push_back(static_cast<std::uint8_t>(r & 0xFF));
  }
  sim_append_crc(f);
  return f;
}

std::vector<std::uint8_t> bcd_reply(const DeviceProfile& p, std::uint32_t address, std::uint8_t cmd,
                                    const DeviceValues& v) {
  std::vector<std::uint8_t> data;
  if (cmd == 0x04) {
    for (const auto& f : p.fields) {
      std::vector<std::uint8_t> b;
      if (f.role == 'x')
        b = sim_encode_bcd(v.x_deg, f.bytes, f.decimals);
      else if (f.role == 'y')
        b = sim_encode_bcd(v.y_deg, f.bytes, f.decimals);
      else if (f.role == 't')
        b = sim_encode_bcd(v.temperature_c, f.bytes, f.decimals);
      else
        b.assign(f.bytes, 0);
      data.insert(data.end(), b.begin(), b.end());
    }
  } else {
    data.push_back(0x00);  // docs/devices.md §2: reply 00 ok
  }
  std::vector<std::uint8_t> out{
      p.header, static_cast<std::uint8_t>(1 + p.address_width + 1 + data.size() + 1)};
  for (std::size_t i = 0; i < p.address_width; ++i)
    out.push_back(static_cast<std::uint8_t>((address >> (8 * (p.address_width - 1 - i))) & 0xFF));
  out.push_back(static_cast<std::uint8_t>(cmd | 0x80));
  out.insert(out.end(), data.begin(), data.end());
  out.push_back(sim_sum8(std::span(out).subspan(1)));
  return out;
}

}  // namespace plumb::sim
