// SPDX-License-Identifier: Apache-2.0
// A capability of a drivers::Bus that keeps a silence between transactions, so that the bus
// poller can wait for it in its own sleep (issue 12 "Wake-ups").
#pragma once

#include "plumb/time.hpp"

namespace plumb::drivers {

// Implemented besides drivers::Bus by the serial buses (Modbus RTU, BCD); the poller finds it
// with dynamic_cast once and otherwise treats the bus as ready at any time.
class PacedBus {
 public:
  virtual ~PacedBus() = default;
  PacedBus() = default;
  PacedBus(const PacedBus&) = delete;
  PacedBus& operator=(const PacedBus&) = delete;

  // The earliest CLOCK_MONOTONIC time at which the next request may go out: the end of the
  // last transaction plus inter_request_pause_ms, the silence kept after every frame
  // (docs/devices.md "Between transactions"); in the past when the pause is over. A poller
  // waits for it in its own sleep, so that the pause is not a second sleep inside poll();
  // a poll() called earlier still keeps the pause itself.
  [[nodiscard]] virtual MonoTime ready_at() const noexcept = 0;
};

}  // namespace plumb::drivers
