// SPDX-License-Identifier: Apache-2.0
// The stored names of event kinds and history sources (types.hpp; docs/storage.md): what the
// events table holds and what `events --kind` and the protocol accept.
#include <string>

#include "plumb/storage/types.hpp"

namespace plumb::storage {

const char* to_string(EventKind kind) noexcept {
  switch (kind) {
    case EventKind::sensor_state:
      return "sensor_state";
    case EventKind::power_cycle:
      return "power_cycle";
    case EventKind::daemon_start:
      return "daemon_start";
    case EventKind::daemon_stop:
      return "daemon_stop";
    case EventKind::reload:
      return "reload";
    case EventKind::calibration_change:
      return "calibration_change";
    case EventKind::storage_fault:
      return "storage_fault";
    case EventKind::storage_resumed:
      return "storage_resumed";
    case EventKind::storage_note:
      return "storage_note";
    case EventKind::access_denied:
      return "access_denied";
    case EventKind::clock_step:
      return "clock_step";
    case EventKind::tower_reference:
      return "tower_reference";
    case EventKind::power_fail:
      return "power_fail";
    case EventKind::power_restored:
      return "power_restored";
    case EventKind::uplink_connected:
      return "uplink_connected";
    case EventKind::uplink_disconnected:
      return "uplink_disconnected";
    case EventKind::uplink_auth_failed:
      return "uplink_auth_failed";
    case EventKind::gap:
      return "gap";
    case EventKind::alarm_raised:
      return "alarm_raised";
    case EventKind::alarm_cleared:
      return "alarm_cleared";
    case EventKind::alarm_acknowledged:
      return "alarm_acknowledged";
    case EventKind::alarm_hook_failed:
      return "alarm_hook_failed";
    case EventKind::clock_sync:
      return "clock_sync";
    case EventKind::boot:
      return "boot";
  }
  return "storage_note";
}

std::optional<EventKind> event_kind_from_string(const std::string& s) noexcept {
  for (int i = 0; i <= static_cast<int>(EventKind::boot); ++i) {
    const auto k = static_cast<EventKind>(i);
    if (s == to_string(k)) return k;
  }
  return std::nullopt;
}

const char* to_string(HistorySource s) noexcept {
  switch (s) {
    case HistorySource::raw:
      return "raw";
    case HistorySource::minute:
      return "minute";
    case HistorySource::hour:
      return "hour";
  }
  return "raw";
}

}  // namespace plumb::storage
