// SPDX-License-Identifier: Apache-2.0
// The stored names of event kinds and history sources (types.hpp; docs/storage.md): what the
// events table holds and what `events --kind` and the protocol accept.
#include <iterator>
#include <string>

#include "plumb/enum_names.hpp"
#include "plumb/storage/types.hpp"

namespace plumb::storage {
namespace {

constexpr EnumName<EventKind> kEventKindNames[] = {
    {EventKind::sensor_state, "sensor_state"},
    {EventKind::power_cycle, "power_cycle"},
    {EventKind::daemon_start, "daemon_start"},
    {EventKind::daemon_stop, "daemon_stop"},
    {EventKind::reload, "reload"},
    {EventKind::calibration_change, "calibration_change"},
    {EventKind::storage_fault, "storage_fault"},
    {EventKind::storage_resumed, "storage_resumed"},
    {EventKind::storage_note, "storage_note"},
    {EventKind::access_denied, "access_denied"},
    {EventKind::clock_step, "clock_step"},
    {EventKind::tower_reference, "tower_reference"},
    {EventKind::power_fail, "power_fail"},
    {EventKind::power_restored, "power_restored"},
    {EventKind::uplink_connected, "uplink_connected"},
    {EventKind::uplink_disconnected, "uplink_disconnected"},
    {EventKind::uplink_auth_failed, "uplink_auth_failed"},
    {EventKind::gap, "gap"},
    {EventKind::alarm_raised, "alarm_raised"},
    {EventKind::alarm_cleared, "alarm_cleared"},
    {EventKind::alarm_acknowledged, "alarm_acknowledged"},
    {EventKind::alarm_hook_failed, "alarm_hook_failed"},
    {EventKind::clock_sync, "clock_sync"},
    {EventKind::boot, "boot"},
};
// The events table stores these names: one for each kind, `boot` the last of them.
static_assert(std::size(kEventKindNames) == static_cast<std::size_t>(EventKind::boot) + 1);

constexpr EnumName<HistorySource> kHistorySourceNames[] = {
    {HistorySource::raw, "raw"},
    {HistorySource::minute, "minute"},
    {HistorySource::hour, "hour"},
};

}  // namespace

const char* to_string(EventKind kind) noexcept {
  return name_of(kEventKindNames, kind, "storage_note");
}

std::optional<EventKind> event_kind_from_string(const std::string& s) noexcept {
  return from_name(kEventKindNames, s);
}

const char* to_string(HistorySource s) noexcept { return name_of(kHistorySourceNames, s, "raw"); }

}  // namespace plumb::storage
