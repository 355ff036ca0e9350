// SPDX-License-Identifier: Apache-2.0
// What an alarm change becomes outside the engine (alarm_monitor.hpp): its stored state
// row, its event kind and detail, the hook's environment, and a stored row read back as a
// status at start (docs/alarms.md "Events", "Hook").
#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include "alarm_monitor.hpp"

namespace plumb::daemon {
namespace {

using json = nlohmann::json;

std::string number_text(double v) { return fmt::format("{}", v); }

}  // namespace

storage::EventKind alarm_event_kind(alarms::ChangeKind k) {
  switch (k) {
    case alarms::ChangeKind::raised:
      return storage::EventKind::alarm_raised;
    case alarms::ChangeKind::cleared:
      return storage::EventKind::alarm_cleared;
    case alarms::ChangeKind::acknowledged:
      return storage::EventKind::alarm_acknowledged;
  }
  return storage::EventKind::alarm_raised;
}

std::optional<alarms::AlarmStatus> alarm_status_of(const storage::AlarmStateRow& row) {
  const auto sev = alarms::severity_from_string(row.severity);
  if (!sev) return std::nullopt;
  alarms::AlarmStatus s;
  s.severity = *sev;
  s.acknowledged = row.acknowledged && *sev != alarms::Severity::ok;
  s.acknowledged_by = row.acknowledged_by;
  s.reason = row.reason;
  s.since_utc_ns = row.since_utc_ns;
  s.value = row.value;
  return s;
}

storage::AlarmStateRow alarm_state_row(const alarms::AlarmSpec& spec,
                                       const alarms::AlarmStatus& status,
                                       const alarms::Change& change, double limit) {
  storage::AlarmStateRow row;
  row.id = spec.id;
  row.kind = alarms::to_string(spec.kind);
  row.severity = alarms::to_string(status.severity);
  row.acknowledged = status.acknowledged;
  row.acknowledged_by = status.acknowledged_by;
  row.reason = status.reason;
  row.value = change.value;
  row.limit = limit;
  row.unit = alarms::unit_of(spec.kind);
  row.since_utc_ns = status.since_utc_ns;
  row.updated_utc_ns = change.utc_ns;
  return row;
}

std::string alarm_event_detail(const alarms::AlarmSpec& spec, const alarms::Change& change,
                               const alarms::AlarmStatus& status) {
  json j = {{"id", spec.id},
            {"kind", alarms::to_string(spec.kind)},
            {"state", alarms::to_string(change.state)},
            {"previous_state", alarms::to_string(change.previous)},
            {"value", change.value},
            {"limit", change.limit},
            {"unit", alarms::unit_of(spec.kind)}};
  if (!spec.level.empty()) j["level"] = spec.level;
  if (!spec.from_level.empty()) j["from_level"] = spec.from_level;
  if (spec.kind == alarms::Kind::silent && !spec.sensors.empty()) j["sensor"] = spec.sensors[0];
  if (spec.kind == alarms::Kind::disagreement) j["sensors"] = spec.sensors;
  if (change.kind == alarms::ChangeKind::acknowledged) {
    j["acknowledged_by"] = status.acknowledged_by;
    j["reason"] = status.reason;
  }
  return j.dump();
}

HookRun alarm_hook_run(const alarms::AlarmSpec& spec, const alarms::Change& change) {
  HookRun r;
  r.alarm_id = spec.id;
  r.env = {{"PLUMB_ALARM_ID", spec.id},
           {"PLUMB_ALARM_KIND", alarms::to_string(spec.kind)},
           {"PLUMB_ALARM_STATE", alarms::to_string(change.state)},
           {"PLUMB_ALARM_PREVIOUS_STATE", alarms::to_string(change.previous)},
           {"PLUMB_ALARM_VALUE", number_text(change.value)},
           {"PLUMB_ALARM_LIMIT", number_text(change.limit)},
           {"PLUMB_ALARM_UNIT", alarms::unit_of(spec.kind)},
           {"PLUMB_ALARM_UTC_NS", std::to_string(change.utc_ns)}};
  return r;
}

}  // namespace plumb::daemon
