// SPDX-License-Identifier: Apache-2.0
// The names of the poller's sensor states and event kinds, as the events and status show them.
#include "plumb/poller/bus_poller.hpp"

namespace plumb::poller {

const char* to_string(SensorState s) noexcept {
  switch (s) {
    case SensorState::ok:
      return "ok";
    case SensorState::degraded:
      return "degraded";
    case SensorState::faulted:
      return "faulted";
  }
  return "unknown";
}

const char* to_string(EventKind k) noexcept {
  switch (k) {
    case EventKind::state_change:
      return "state_change";
    case EventKind::power_cycle:
      return "power_cycle";
    case EventKind::queue_overflow:
      return "queue_overflow";
    case EventKind::rebaseline:
      return "rebaseline";
    case EventKind::deadline_overrun:
      return "deadline_overrun";
  }
  return "unknown";
}

}  // namespace plumb::poller
