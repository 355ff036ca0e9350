// SPDX-License-Identifier: Apache-2.0
// Helpers shared by the two serial bus implementations (private to drivers/src): timing,
// draining, and what a bus does with its port and its sensor after a failed transaction.
#pragma once

#include <algorithm>
#include <cstdint>
#include <ctime>

#include "plumb/drivers/driver.hpp"
#include "recovery.hpp"
#include "plumb/time.hpp"

namespace plumb::drivers::detail {

// Sleeps until mono_ns (CLOCK_MONOTONIC), returning at once if it has passed.
inline void sleep_until_mono(std::int64_t mono_ns) {
  if (mono_ns <= monotonic_ns()) return;
  timespec ts{static_cast<time_t>(mono_ns / kNsPerS), static_cast<long>(mono_ns % kNsPerS)};
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

// Discards input on fd until it has been quiet for quiet_ns or the deadline passes, so that
// the tail of a bad or late frame does not poison the next transaction.
void drain_until_quiet(int fd, std::int64_t quiet_ns, std::int64_t deadline_mono_ns);

// Time of one character on the line: start + data + parity + stop bits (MB Serial Line §2.5.1).
inline std::int64_t char_time_ns(const SerialSettings& s) {
  const int bits = 1 + s.data_bits + (s.parity == 'N' ? 0 : 1) + s.stop_bits;
  return static_cast<std::int64_t>(bits) * kNsPerS / s.baud;
}

// Silence that ends a bad frame's tail: four characters, at least 2 ms (scheduling).
inline std::int64_t frame_quiet_ns(const SerialSettings& s) {
  return std::max<std::int64_t>(4 * char_time_ns(s), 2 * kNsPerMs);
}

// What the port needs after a failed transaction: a lost port is closed (the next poll
// reopens it); after a bad frame the line is drained until quiet, so that its tail does not
// become the next reply; a timeout or a good frame with a bad value leaves it as it is.
enum class AfterFailure : std::uint8_t { keep, close, drain };
constexpr AfterFailure after_failure(DriverErrc code) noexcept {
  switch (code) {
    case DriverErrc::port_unavailable:
      return AfterFailure::close;
    case DriverErrc::checksum:
    case DriverErrc::framing:
    case DriverErrc::wrong_address:
      return AfterFailure::drain;
    default:
      return AfterFailure::keep;
  }
}


}  // namespace plumb::drivers::detail
