// SPDX-License-Identifier: Apache-2.0
// The names of the poller's sensor states and event kinds, as the events and status show them.
#include "plumb/enum_names.hpp"
#include "plumb/poller/bus_poller.hpp"

namespace plumb::poller {
namespace {

constexpr EnumName<SensorState> kSensorStateNames[] = {
    {SensorState::ok, "ok"},
    {SensorState::degraded, "degraded"},
    {SensorState::faulted, "faulted"},
};

constexpr EnumName<EventKind> kEventKindNames[] = {
    {EventKind::state_change, "state_change"},         {EventKind::power_cycle, "power_cycle"},
    {EventKind::queue_overflow, "queue_overflow"},     {EventKind::rebaseline, "rebaseline"},
    {EventKind::deadline_overrun, "deadline_overrun"},
};

}  // namespace

const char* to_string(SensorState s) noexcept { return name_of(kSensorStateNames, s, "unknown"); }

const char* to_string(EventKind k) noexcept { return name_of(kEventKindNames, k, "unknown"); }

}  // namespace plumb::poller
