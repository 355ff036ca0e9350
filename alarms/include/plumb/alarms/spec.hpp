// SPDX-License-Identifier: Apache-2.0
// What an alarm is: its kind, limits, hysteresis, persistence and smoothing (docs/alarms.md).
//
// Configured as [[alarm]] tables (config/src/alarm_config.cpp). The quantities and their
// signs follow docs/conventions.md §5 (tower frame, axis tilts, displacements); the
// plumbness presets are the tower standards' figures quoted in docs/alarms.md "Presets", for
// the site engineer to confirm.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace plumb::alarms {

enum class Kind : std::uint8_t {
  plumbness,     // |horizontal offset between two levels (or base to level)| / height difference
  tilt,          // tilt magnitude of a level (deg)
  displacement,  // |top displacement| (mm)
  rate,          // change of a level's tilt per hour over a window (deg/h)
  disagreement,  // two sensors of one level disagree (deg): a sensor fault, not a tower one
  silent,        // a sensor with no sample for a time (s)
};
const char* to_string(Kind k) noexcept;
std::optional<Kind> kind_from_string(std::string_view s) noexcept;
// The unit of an alarm's value and limits: "m/m", "deg", "mm", "deg/h", "deg", "s".
const char* unit_of(Kind k) noexcept;
// The kinds that are about the tower's structure (a disagreement or a silent sensor is not).
bool is_structural(Kind k) noexcept;

enum class Severity : std::uint8_t { ok, warn, alarm };
const char* to_string(Severity s) noexcept;
std::optional<Severity> severity_from_string(std::string_view s) noexcept;

// The state people see: ok, warn, alarm, or acknowledged (warn or alarm, acknowledged).
enum class State : std::uint8_t { ok, warn, alarm, acknowledged };
const char* to_string(State s) noexcept;

// What a structural value is measured against (docs/alarms.md "Reference epoch").
enum class Against : std::uint8_t {
  absolute,   // the value now ("total")
  reference,  // the change since the tower's reference epoch (conventions.md §5)
};
const char* to_string(Against a) noexcept;

// A documented preset limit for plumbness (docs/alarms.md "Presets"): a ratio of horizontal
// offset to vertical distance.
struct Preset {
  const char* name;
  double limit;        // m/m
  const char* source;  // the standard and clause as docs/alarms.md quotes it
};
std::span<const Preset> plumbness_presets() noexcept;
const Preset* find_preset(std::string_view name) noexcept;

struct AlarmSpec {
  std::string id;
  Kind kind = Kind::tilt;
  std::optional<double> warn_limit;   // in unit_of(kind); at least one of the two
  std::optional<double> alarm_limit;  // (warn_limit < alarm_limit when both)
  double hysteresis = 0.9;  // a raised severity clears when the value is below hysteresis * limit
  double persistence_s = 0.0;     // the condition must hold this long to raise (and to clear)
  double window_s = 60.0;         // smoothing window (moving mean); 0 = the latest value only
  double rate_window_s = 3600.0;  // rate: the change is taken over this span
  Against against = Against::absolute;
  std::string level;       // tilt, rate, disagreement: the level; plumbness: the upper level
  std::string from_level;  // plumbness: the lower level; empty = the tower base
  std::vector<std::string> sensors;  // disagreement: two sensor ids; silent: one
  std::string preset;                // plumbness: the preset the limit came from (empty: none)
  int line = 0;                      // line of its [[alarm]] header, for messages
  std::string key;                   // "alarm[0]", for messages
};

// [alarms]: the notification hook (docs/alarms.md "Hook").
struct HookSettings {
  std::string command;      // on_alarm: a program run (no shell) at every alarm event
  double timeout_s = 10.0;  // on_alarm_timeout_s: killed (SIGKILL) after this long
  std::int64_t queue = 16;  // on_alarm_queue: runs waiting at most; the oldest is dropped
};

}  // namespace plumb::alarms
