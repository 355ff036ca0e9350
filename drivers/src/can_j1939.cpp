// SPDX-License-Identifier: Apache-2.0
// SAE J1939 slope-sensor codecs and the averager (docs/devices.md §4, J1939-71 ranges).
#include "plumb/drivers/can_j1939.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace plumb::drivers::j1939 {

J1939Id parse_id(std::uint32_t id29) noexcept {
  J1939Id id;
  id.priority = static_cast<std::uint8_t>((id29 >> 26) & 0x7);
  const std::uint32_t rdp = (id29 >> 24) & 0x3;  // reserved (EDP) and data page
  const auto pf = static_cast<std::uint8_t>((id29 >> 16) & 0xFF);
  const auto ps = static_cast<std::uint8_t>((id29 >> 8) & 0xFF);
  id.source = static_cast<std::uint8_t>(id29 & 0xFF);
  if (pf >= kPduBroadcastMin) {
    id.pgn = (rdp << 16) | (static_cast<std::uint32_t>(pf) << 8) | ps;
    id.destination = 0xFF;
  } else {
    id.pgn = (rdp << 16) | (static_cast<std::uint32_t>(pf) << 8);
    id.destination = ps;
  }
  return id;
}

std::uint32_t encode_id(const J1939Id& id) noexcept {
  const std::uint32_t pf = (id.pgn >> 8) & 0xFF;
  const std::uint32_t ps = pf >= kPduBroadcastMin ? id.pgn & 0xFF : id.destination;
  return (static_cast<std::uint32_t>(id.priority & 0x7) << 26) | (((id.pgn >> 16) & 0x3) << 24) |
         (pf << 16) | (ps << 8) | id.source;
}

namespace {

DriverStatus check_frame(const CanFrame& f, std::uint32_t pgn, std::uint8_t source,
                         const char* what) {
  if (!f.extended || f.rtr)
    return driver_fail(DriverErrc::framing, fmt::format("{}: not an extended data frame", what));
  const auto id = parse_id(f.id);
  if (id.pgn != pgn)
    return driver_fail(DriverErrc::framing, fmt::format("{}: PGN {} (0x{:04X}), expected {}", what,
                                                        id.pgn, id.pgn, pgn));
  if (id.source != source)
    return driver_fail(
        DriverErrc::wrong_address,
        fmt::format("{}: from source address {}, expected {}", what, id.source, source));
  if (f.len < 8)
    return driver_fail(DriverErrc::framing, fmt::format("{}: {} data bytes, need 8", what, f.len));
  return {};
}

std::uint32_t le(const CanFrame& f, std::size_t at, std::size_t n) {
  std::uint32_t v = 0;
  for (std::size_t k = 0; k < n; ++k) v |= static_cast<std::uint32_t>(f.data[at + k]) << (8 * k);
  return v;
}

std::uint32_t raw_of(double value, double offset, double per_bit, std::uint32_t max_valid) {
  const double r = std::round((value - offset) / per_bit);
  return static_cast<std::uint32_t>(std::clamp(r, 0.0, static_cast<double>(max_valid)));
}

}  // namespace

DriverResult<SlopeSample> decode_ssi(const CanFrame& f, std::uint8_t source) {
  if (auto s = check_frame(f, kPgnSsi, source, "SSI"); !s) return unexpected(s.error());
  const std::uint32_t pitch = le(f, 0, 2), roll = le(f, 2, 2), rate = le(f, 4, 2);
  if (pitch > kMaxValid16 || roll > kMaxValid16)
    return driver_fail(
        DriverErrc::out_of_range,
        fmt::format("SSI: pitch 0x{:04X} / roll 0x{:04X} is error or not available", pitch, roll));
  SlopeSample s;
  s.pitch_deg = pitch * kSsiDegPerBit + kSsiOffsetDeg;
  s.roll_deg = roll * kSsiDegPerBit + kSsiOffsetDeg;
  if (rate <= kMaxValid16)
    s.pitch_rate_deg_per_s = rate * kSsiRateDegPerSPerBit + kSsiRateOffsetDegPerS;
  s.flags = f.data[6];
  s.latency_ms = f.data[7] * kLatencyMsPerBit;
  return s;
}

DriverResult<SlopeSample> decode_ssi2(const CanFrame& f, std::uint8_t source) {
  if (auto s = check_frame(f, kPgnSsi2, source, "SSI2"); !s) return unexpected(s.error());
  const std::uint32_t pitch = le(f, 0, 3), roll = le(f, 3, 3);
  if (pitch > kMaxValid24 || roll > kMaxValid24)
    return driver_fail(
        DriverErrc::out_of_range,
        fmt::format("SSI2: pitch 0x{:06X} / roll 0x{:06X} is error or not available", pitch, roll));
  SlopeSample s;
  s.pitch_deg = pitch * kSsi2DegPerBit + kSsi2OffsetDeg;
  s.roll_deg = roll * kSsi2DegPerBit + kSsi2OffsetDeg;
  s.flags = f.data[6];
  s.latency_ms = f.data[7] * kLatencyMsPerBit;
  return s;
}

CanFrame encode_ssi(std::uint8_t source, const SlopeSample& s) {
  const std::uint32_t p = raw_of(s.pitch_deg, kSsiOffsetDeg, kSsiDegPerBit, kMaxValid16);
  const std::uint32_t r = raw_of(s.roll_deg, kSsiOffsetDeg, kSsiDegPerBit, kMaxValid16);
  const std::uint32_t rate = s.pitch_rate_deg_per_s
                                 ? raw_of(*s.pitch_rate_deg_per_s, kSsiRateOffsetDegPerS,
                                          kSsiRateDegPerSPerBit, kMaxValid16)
                                 : 0xFFFF;
  const auto lat = static_cast<std::uint8_t>(
      std::clamp(std::round(s.latency_ms / kLatencyMsPerBit), 0.0, 250.0));
  const std::uint8_t b[8] = {static_cast<std::uint8_t>(p),
                             static_cast<std::uint8_t>(p >> 8),
                             static_cast<std::uint8_t>(r),
                             static_cast<std::uint8_t>(r >> 8),
                             static_cast<std::uint8_t>(rate),
                             static_cast<std::uint8_t>(rate >> 8),
                             s.flags,
                             lat};
  return make_frame(encode_id({kDefaultPriority, kPgnSsi, 0xFF, source}), true, b);
}

CanFrame encode_ssi2(std::uint8_t source, const SlopeSample& s) {
  const std::uint32_t p = raw_of(s.pitch_deg, kSsi2OffsetDeg, kSsi2DegPerBit, kMaxValid24);
  const std::uint32_t r = raw_of(s.roll_deg, kSsi2OffsetDeg, kSsi2DegPerBit, kMaxValid24);
  const auto lat = static_cast<std::uint8_t>(
      std::clamp(std::round(s.latency_ms / kLatencyMsPerBit), 0.0, 250.0));
  const std::uint8_t b[8] = {static_cast<std::uint8_t>(p),
                             static_cast<std::uint8_t>(p >> 8),
                             static_cast<std::uint8_t>(p >> 16),
                             static_cast<std::uint8_t>(r),
                             static_cast<std::uint8_t>(r >> 8),
                             static_cast<std::uint8_t>(r >> 16),
                             s.flags,
                             lat};
  return make_frame(encode_id({kDefaultPriority, kPgnSsi2, 0xFF, source}), true, b);
}

void Averager::add(double x, double y) noexcept {
  ++n_;
  const double n = static_cast<double>(n_);
  const double dx = x - mx_, dy = y - my_;
  mx_ += dx / n;
  my_ += dy / n;
  m2x_ += dx * (x - mx_);
  m2y_ += dy * (y - my_);
}

double Averager::stddev_x() const noexcept {
  return n_ < 2 ? 0.0 : std::sqrt(m2x_ / static_cast<double>(n_ - 1));
}
double Averager::stddev_y() const noexcept {
  return n_ < 2 ? 0.0 : std::sqrt(m2y_ / static_cast<double>(n_ - 1));
}

}  // namespace plumb::drivers::j1939
