// SPDX-License-Identifier: Apache-2.0
// Internal to plumb::poller: BusPoller's per-sensor and per-power-line state, shared by
// bus_poller.cpp and power_cycle.cpp, and the output group of the pollers that share one
// consumer (output_group.cpp).
#pragma once

#include <cstdint>
#include <optional>

#include "plumb/poller/bus_poller.hpp"

namespace plumb::poller {

struct BusPoller::Sensor {
  SensorPlan plan;
  ReadingValidator validator;
  SensorStatus st;
  Nanos interval{0};
  Nanos backoff{0};
  int retries_left = 0;
  bool retry_pending = false;
  int failures_since_cycle = 0;
  bool carried_schedule = false;  // next_due came from the previous poller (reload)
};

struct BusPoller::Switch {
  enum class Phase : std::uint8_t { idle, off, settling };
  PowerSwitchPlan plan;
  Phase phase = Phase::idle;
  MonoTime phase_end{};
  std::optional<MonoTime> last_cycle;
  bool refusal_reported = false;
};

namespace detail {

// Pollers that tell one consumer about their output (the daemon's pipeline: every bus of a
// gateway shares its Wakeup) tell it once per round rather than once per bus
// (output_group.cpp).
void output_join(Wakeup* w);
void output_leave(Wakeup* w);
// Adds this poller's new output (if any) to the group's and says whether to notify now.
// burst_end: the poller goes to sleep until a sensor is due.
bool output_note(Wakeup* w, bool new_output, bool burst_end, MonoTime now);
void output_awake(Wakeup* w);

}  // namespace detail
}  // namespace plumb::poller
