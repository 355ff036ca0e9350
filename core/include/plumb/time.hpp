// SPDX-License-Identifier: Apache-2.0
// Time stamps: UTC nanoseconds for people and storage, monotonic nanoseconds for scheduling.
//
// The wall clock can jump (NTP, RTC-less boot); every sample therefore carries both. Neither
// value is ever compared across the two clocks.
#pragma once

#include <chrono>
#include <cstdint>
#include <ctime>
#include <type_traits>

namespace plumb {

struct Timestamp {
  std::int64_t utc_ns = 0;    // CLOCK_REALTIME, nanoseconds since 1970-01-01T00:00:00Z
  std::int64_t mono_ns = 0;   // CLOCK_MONOTONIC, nanoseconds since boot (this boot only)
  bool utc_unsynced = false;  // the kernel reported the wall clock unsynchronised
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

// Monotonic time and durations at the interfaces between components (the Clock seam, the
// drivers' deadlines, the poller's schedule). std::chrono::steady_clock is CLOCK_MONOTONIC in
// libstdc++ with nanosecond ticks, so a MonoTime counts the same nanoseconds as
// monotonic_ns() and Timestamp::mono_ns (docs/conventions.md §1): converting between them is
// exact. Stored and logged values (Timestamp, SQLite, JSON) stay integer nanoseconds with
// `_ns` in their names; configuration structs keep integer `_ms` fields that mirror their
// TOML keys, converted once where they reach a schedule.
using MonoTime = std::chrono::steady_clock::time_point;
using Nanos = std::chrono::nanoseconds;
using Millis = std::chrono::milliseconds;
static_assert(std::is_same_v<MonoTime::duration, Nanos>,
              "steady_clock must tick in nanoseconds for exact Timestamp::mono_ns conversion");

[[nodiscard]] constexpr MonoTime mono_time(std::int64_t mono_ns) noexcept {
  return MonoTime(Nanos(mono_ns));
}
[[nodiscard]] constexpr std::int64_t to_mono_ns(MonoTime t) noexcept {
  return t.time_since_epoch().count();
}
[[nodiscard]] inline MonoTime mono_now() noexcept { return mono_time(monotonic_ns()); }
// A duration as a whole number of milliseconds rounded up (for poll(2)-style timeouts).
[[nodiscard]] constexpr std::int64_t ceil_ms(Nanos d) noexcept {
  return std::chrono::ceil<Millis>(d).count();
}

}  // namespace plumb
