// SPDX-License-Identifier: Apache-2.0
// Pure SAE J1939 codecs for slope sensors: 29-bit identifiers, SSI and SSI2, and averaging.
//
// Sources: docs/devices.md §4 (identifier layout, SSI PGN 61459 / SSI2 PGN 61481 byte layout and
// scaling, 10 ms repeat, priority 3) and J1939-71's parameter ranges for the "error" and
// "not available" values (2-byte parameters above 0xFAFF, 3-byte above 0xFAFFFF).
// Byte numbers in docs/devices.md count from 1; the code counts from 0.
#pragma once

#include <cstdint>
#include <optional>

#include "plumb/drivers/can_frame.hpp"
#include "plumb/drivers/driver.hpp"

namespace plumb::drivers::j1939 {

inline constexpr std::uint32_t kPgnSsi = 61459;        // 0xF013 (docs/devices.md §4)
inline constexpr std::uint32_t kPgnSsi2 = 61481;       // 0xF029 (docs/devices.md §4)
inline constexpr std::uint8_t kDefaultPriority = 3;    // docs/devices.md §4
inline constexpr std::int64_t kRepeatMs = 10;          // docs/devices.md §4
inline constexpr std::uint8_t kPduBroadcastMin = 240;  // PF >= 240: PDU2, PS is group extension
// SSI: 0.002 deg/bit, offset -64 deg (docs/devices.md §4).
inline constexpr double kSsiDegPerBit = 0.002;
inline constexpr double kSsiOffsetDeg = -64.0;
inline constexpr double kSsiRateDegPerSPerBit = 0.002;
inline constexpr double kSsiRateOffsetDegPerS = -64.0;
// SSI2: 1/32768 deg/bit, offset -250 deg (docs/devices.md §4).
inline constexpr double kSsi2DegPerBit = 1.0 / 32768.0;
inline constexpr double kSsi2OffsetDeg = -250.0;
inline constexpr double kLatencyMsPerBit = 0.5;  // byte 8 of both (docs/devices.md §4)
// J1939-71 parameter ranges: larger raw values signal an error or "not available".
inline constexpr std::uint32_t kMaxValid16 = 0xFAFF;
inline constexpr std::uint32_t kMaxValid24 = 0xFAFFFF;

struct J1939Id {
  std::uint8_t priority = kDefaultPriority;
  std::uint32_t pgn = 0;
  std::uint8_t destination = 0xFF;  // PDU1 only; 0xFF (global) for PDU2
  std::uint8_t source = 0;
};
// 29-bit identifier: priority 28-26, reserved 25, data page 24, PF 23-16, PS 15-8, SA 7-0.
J1939Id parse_id(std::uint32_t id29) noexcept;
std::uint32_t encode_id(const J1939Id& id) noexcept;

struct SlopeSample {
  double pitch_deg = 0.0;
  double roll_deg = 0.0;
  std::optional<double> pitch_rate_deg_per_s;  // SSI only
  std::uint8_t flags = 0;  // byte 7: 2-bit fields, kept raw (meanings not in docs/devices.md)
  double latency_ms = 0.0;
};

// Decodes an SSI (kPgnSsi) or SSI2 (kPgnSsi2) frame from `source`. framing for another PGN,
// a standard id or a short frame; wrong_address for another source address; out_of_range
// when pitch or roll is "error" / "not available".
DriverResult<SlopeSample> decode_ssi(const CanFrame& f, std::uint8_t source);
DriverResult<SlopeSample> decode_ssi2(const CanFrame& f, std::uint8_t source);
// Encoders for the simulator and test frames (clamped to the valid range).
CanFrame encode_ssi(std::uint8_t source, const SlopeSample& s);
CanFrame encode_ssi2(std::uint8_t source, const SlopeSample& s);

// Mean and spread of samples over one output period (Welford's algorithm).
class Averager {
 public:
  void add(double x, double y) noexcept;
  [[nodiscard]] std::size_t count() const noexcept { return n_; }
  [[nodiscard]] double mean_x() const noexcept { return mx_; }
  [[nodiscard]] double mean_y() const noexcept { return my_; }
  // Sample standard deviation (0 for fewer than two samples).
  [[nodiscard]] double stddev_x() const noexcept;
  [[nodiscard]] double stddev_y() const noexcept;
  void reset() noexcept { *this = Averager{}; }

 private:
  std::size_t n_ = 0;
  double mx_ = 0.0, my_ = 0.0, m2x_ = 0.0, m2y_ = 0.0;
};

}  // namespace plumb::drivers::j1939
