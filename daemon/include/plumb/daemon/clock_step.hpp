// SPDX-License-Identifier: Apache-2.0
// Wall-clock steps seen by plumbd's main loop (issue 17; docs/storage.md "Clock steps").
//
// Two detectors, both cheap: a CLOCK_REALTIME timerfd armed with TFD_TIMER_CANCEL_ON_SET,
// which becomes readable (read: ECANCELED) when the clock is set, and a comparison of
// CLOCK_REALTIME - CLOCK_MONOTONIC between two checks. The second also catches a step the
// kernel does not announce (a clock seen through an LD_PRELOAD shim, a VM resumed); NTP's
// slewing changes the difference by at most 0.5 ms/s, far below the threshold.
//
// Self-contained: the main loop polls fd() (readable on a set) and calls check() on every
// wake-up (it wakes at least once a second anyway).
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "plumb/storage/types.hpp"
#include "plumb/time.hpp"
#include "plumb/unique_fd.hpp"

namespace plumb::daemon {

// A step is a change of realtime - monotonic of more than this between two checks (100 ms:
// ntpd steps from 128 ms on, chronyd's makestep from 1 s; docs/storage.md "Clock steps").
inline constexpr std::int64_t kClockStepThresholdNs = 100'000'000;

struct ClockStep {
  std::int64_t step_ns = 0;      // new minus old wall time at the same monotonic instant
  Timestamp after;               // the clocks when it was seen
  bool kernel_notified = false;  // the timerfd reported a clock set
};

class ClockStepWatch {
 public:
  explicit ClockStepWatch(std::int64_t threshold_ns = kClockStepThresholdNs);
  // The timerfd (readable when CLOCK_REALTIME was set), or -1 when it could not be made
  // (the comparison still works).
  [[nodiscard]] int fd() const noexcept { return timer_.get(); }
  // A step since the last call, if any (reads and re-arms the timerfd).
  std::optional<ClockStep> check();

 private:
  void arm();
  UniqueFd timer_;
  std::int64_t threshold_ns_;
  std::int64_t offset_ns_;  // realtime - monotonic at the last check
};

// The event stored for a step: kind clock_step, detail with its size and direction.
storage::Event clock_step_event(const ClockStep& s);
// One line for the log and the event detail ("wall clock stepped back by 86400.000 s ...").
std::string describe(const ClockStep& s);

}  // namespace plumb::daemon
