// SPDX-License-Identifier: Apache-2.0
// Helpers shared by the two serial bus implementations (private to drivers/src): timing,
// draining, and what a bus does with its port and its sensor after a failed transaction.
#pragma once

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <ctime>

#include "plumb/drivers/driver.hpp"
#include "plumb/time.hpp"
#include "recovery.hpp"

namespace plumb::drivers::detail {

// A non-negative duration (or a CLOCK_MONOTONIC time since its epoch) as a timespec, for
// the system calls that take one (clock_nanosleep, ppoll).
inline timespec to_timespec(Nanos d) noexcept {
  const auto s = std::chrono::duration_cast<std::chrono::seconds>(d);
  return timespec{static_cast<time_t>(s.count()), static_cast<long>((d - s).count())};
}

// Sleeps until `until` (CLOCK_MONOTONIC), returning at once if it has passed.
inline void sleep_until_mono(MonoTime until) {
  if (until <= mono_now()) return;
  const timespec ts = to_timespec(until.time_since_epoch());
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

// Discards input on fd until it has been quiet for `quiet` or the deadline passes, so that
// the tail of a bad or late frame does not poison the next transaction.
void drain_until_quiet(int fd, Nanos quiet, MonoTime deadline);

// Time of one character on the line: start + data + parity + stop bits (MB Serial Line §2.5.1).
inline Nanos char_time(const SerialSettings& s) {
  const int bits = 1 + s.data_bits + (s.parity == 'N' ? 0 : 1) + s.stop_bits;
  return Nanos(static_cast<std::int64_t>(bits) * kNsPerS / s.baud);
}

// Silence that ends a bad frame's tail: four characters, at least 2 ms (scheduling).
inline Nanos frame_quiet(const SerialSettings& s) {
  return std::max<Nanos>(4 * char_time(s), Millis(2));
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

// Does what after_failure(code) says with the port of a failed transaction: drains the line
// on `fd` until quiet after a bad frame; for a lost port logs "<device>: port lost, closing
// it" and returns true, and the bus then closes the port (the next poll reopens it).
bool recover_line(DriverErrc code, int fd, const SerialSettings& serial, MonoTime deadline);

}  // namespace plumb::drivers::detail
