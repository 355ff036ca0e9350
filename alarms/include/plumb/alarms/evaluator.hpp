// SPDX-License-Identifier: Apache-2.0
// One alarm's state machine: limits, hysteresis, persistence, acknowledgement
// (docs/alarms.md "State machine").
//
// Severity ok < warn < alarm. A higher severity is raised when its condition (value >= its
// limit) has held without a break for persistence_s; a raised severity is cleared when the
// value has stayed below hysteresis * its limit for persistence_s (it then drops to the
// highest lower severity whose hysteresis band still holds, or ok). Acknowledging a warn or
// alarm shows it as "acknowledged" until it clears, or until a higher severity is raised.
// An evaluation "held" (no value, or the value is suspect: a disagreement on a level it
// depends on) changes nothing and breaks every running persistence.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "plumb/alarms/spec.hpp"
#include "plumb/result.hpp"
#include "plumb/time.hpp"

namespace plumb::alarms {

struct Limits {
  std::optional<double> warn;
  std::optional<double> alarm;
  double hysteresis = 0.9;
  Nanos persistence{0};
};
Limits limits_of(const AlarmSpec& spec);

// What is kept of an alarm (stored, docs/storage.md "alarm_states"; restored at start).
struct AlarmStatus {
  Severity severity = Severity::ok;
  bool acknowledged = false;
  std::string acknowledged_by;
  std::string reason;
  std::int64_t since_utc_ns = 0;  // the last change of state
  std::optional<double> value;    // the last evaluated (smoothed) value
  [[nodiscard]] State state() const noexcept {
    if (severity == Severity::ok) return State::ok;
    if (acknowledged) return State::acknowledged;
    return severity == Severity::warn ? State::warn : State::alarm;
  }
};

enum class ChangeKind : std::uint8_t { raised, cleared, acknowledged };

struct Change {
  ChangeKind kind = ChangeKind::raised;
  State previous = State::ok;
  State state = State::ok;
  double value = 0.0;
  double limit = 0.0;  // raised: the limit exceeded; cleared: the limit of the severity left
  std::int64_t utc_ns = 0;
};

class Evaluator {
 public:
  explicit Evaluator(Limits limits) : limits_(limits) {}

  // One evaluation at monotonic time `now` (persistence) and utc_ns (the record). value
  // nullopt or hold: no change, and every running persistence starts again.
  std::optional<Change> update(MonoTime now, std::int64_t utc_ns, std::optional<double> value,
                               bool hold);
  // Acknowledges an active (warn or alarm) state; fails when ok or already acknowledged.
  Result<Change> acknowledge(std::int64_t utc_ns, const std::string& who,
                             const std::string& reason);
  void restore(const AlarmStatus& status);
  [[nodiscard]] const AlarmStatus& status() const noexcept { return status_; }
  [[nodiscard]] const Limits& limits() const noexcept { return limits_; }
  // The limit of a severity (warn/alarm), if configured.
  [[nodiscard]] std::optional<double> limit_of(Severity s) const noexcept;
  // The limit that matters now: of the current severity when raised, else the lowest one.
  [[nodiscard]] double current_limit() const noexcept;
  // The earliest monotonic time at which a running persistence could complete (nullopt:
  // none running), so that a caller without new values knows when to evaluate again.
  [[nodiscard]] std::optional<MonoTime> deadline() const noexcept;
  // True while the value is at or above hysteresis * the lowest limit, or the state is not
  // ok: used for a disagreement to mark its level's values suspect.
  [[nodiscard]] bool engaged() const noexcept;

 private:
  Limits limits_;
  AlarmStatus status_;
  Severity acked_severity_ = Severity::ok;
  // Onsets of running conditions: [warn], [alarm] for raising; for clearing the current
  // severity.
  std::optional<MonoTime> up_since_[3];
  std::optional<MonoTime> down_since_;
  std::optional<double> last_value_;
};

}  // namespace plumb::alarms
