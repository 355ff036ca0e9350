// SPDX-License-Identifier: Apache-2.0
// Time stamps: UTC nanoseconds for people and storage, monotonic nanoseconds for scheduling.
//
// The wall clock can jump (NTP, RTC-less boot); every sample therefore carries both. Neither
// value is ever compared across the two clocks.
#pragma once

#include <cstdint>
#include <ctime>

namespace plumb {

struct Timestamp {
  std::int64_t utc_ns = 0;   // CLOCK_REALTIME, nanoseconds since 1970-01-01T00:00:00Z
  std::int64_t mono_ns = 0;  // CLOCK_MONOTONIC, nanoseconds since boot (this boot only)
  bool utc_unsynced = false; // the kernel reported the wall clock unsynchronised
};

inline std::int64_t clock_ns(clockid_t id) noexcept {
  timespec ts{};
  clock_gettime(id, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

inline std::int64_t monotonic_ns() noexcept { return clock_ns(CLOCK_MONOTONIC); }
inline std::int64_t utc_ns() noexcept { return clock_ns(CLOCK_REALTIME); }

// Both clocks read back to back (monotonic first: it is the one schedules depend on).
inline Timestamp now() noexcept {
  Timestamp t;
  t.mono_ns = monotonic_ns();
  t.utc_ns = utc_ns();
  return t;
}

inline constexpr std::int64_t kNsPerMs = 1'000'000;
inline constexpr std::int64_t kNsPerS = 1'000'000'000;

}  // namespace plumb
