// SPDX-License-Identifier: Apache-2.0
// One alarm's state machine (evaluator.hpp, docs/alarms.md "State machine").
#include "plumb/alarms/evaluator.hpp"

#include <algorithm>
#include <cmath>

namespace plumb::alarms {
namespace {
int rank(Severity s) { return static_cast<int>(s); }
}  // namespace

Limits limits_of(const AlarmSpec& spec) {
  Limits l;
  l.warn = spec.warn_limit;
  l.alarm = spec.alarm_limit;
  l.hysteresis = spec.hysteresis;
  l.persistence = Nanos(std::llround(spec.persistence_s * 1e9));
  return l;
}

std::optional<double> Evaluator::limit_of(Severity s) const noexcept {
  if (s == Severity::warn) return limits_.warn;
  if (s == Severity::alarm) return limits_.alarm;
  return std::nullopt;
}

double Evaluator::current_limit() const noexcept {
  if (auto l = limit_of(status_.severity)) return *l;
  if (limits_.warn) return *limits_.warn;
  return limits_.alarm.value_or(0.0);
}

bool Evaluator::engaged() const noexcept {
  if (status_.severity != Severity::ok) return true;
  if (!last_value_) return false;
  const double lowest = limits_.warn ? *limits_.warn : limits_.alarm.value_or(INFINITY);
  return *last_value_ >= limits_.hysteresis * lowest;
}

std::optional<MonoTime> Evaluator::deadline() const noexcept {
  std::optional<MonoTime> d;
  auto consider = [&](const std::optional<MonoTime>& since) {
    if (!since) return;
    const MonoTime t = *since + limits_.persistence;
    if (!d || t < *d) d = t;
  };
  for (const auto& s : up_since_) consider(s);
  consider(down_since_);
  return d;
}

std::optional<Change> Evaluator::update(MonoTime now, std::int64_t utc_ns,
                                        std::optional<double> value, bool hold) {
  last_value_ = value;
  if (value) status_.value = value;
  if (!value || hold || !std::isfinite(*value)) {
    for (auto& s : up_since_) s.reset();
    down_since_.reset();
    return std::nullopt;
  }
  const double v = *value;
  const Severity cur = status_.severity;
  // Raising: the onset of each higher severity's condition (value >= limit).
  for (Severity s : {Severity::warn, Severity::alarm}) {
    auto& since = up_since_[rank(s)];
    const auto lim = limit_of(s);
    if (rank(s) <= rank(cur) || !lim || v < *lim) {
      since.reset();
    } else if (!since) {
      since = now;
    }
  }
  Severity next = cur;
  for (Severity s : {Severity::alarm, Severity::warn}) {
    const auto& since = up_since_[rank(s)];
    if (since && now - *since >= limits_.persistence) {
      next = s;
      break;
    }
  }
  // Clearing: the current severity's hysteresis band left (value < hysteresis * limit).
  if (next == cur && cur != Severity::ok) {
    const double keep = limits_.hysteresis * limit_of(cur).value_or(0.0);
    if (v >= keep) {
      down_since_.reset();
    } else if (!down_since_) {
      down_since_ = now;
    }
    if (down_since_ && now - *down_since_ >= limits_.persistence) {
      next = Severity::ok;
      if (cur == Severity::alarm && limits_.warn && v >= limits_.hysteresis * *limits_.warn) {
        next = Severity::warn;
      }
    }
  } else {
    down_since_.reset();
  }
  if (next == cur) return std::nullopt;

  Change c;
  c.previous = status_.state();
  c.value = v;
  c.utc_ns = utc_ns;
  if (rank(next) > rank(cur)) {
    c.kind = ChangeKind::raised;
    c.limit = limit_of(next).value_or(0.0);
    // An acknowledgement covers the severity it was given at, not a higher one.
    if (status_.acknowledged && rank(next) > rank(acked_severity_)) {
      status_.acknowledged = false;
      status_.acknowledged_by.clear();
      status_.reason.clear();
    }
  } else {
    c.kind = ChangeKind::cleared;
    c.limit = limit_of(cur).value_or(0.0);
    if (next == Severity::ok) {
      status_.acknowledged = false;
      status_.acknowledged_by.clear();
      status_.reason.clear();
    }
  }
  status_.severity = next;
  status_.since_utc_ns = utc_ns;
  // A higher severity's running onset goes on (warn raised first, alarm after its own time).
  for (int s = 0; s <= rank(next); ++s) up_since_[s].reset();
  if (c.kind == ChangeKind::cleared) {
    for (auto& s : up_since_) s.reset();
  }
  down_since_.reset();
  c.state = status_.state();
  return c;
}

Result<Change> Evaluator::acknowledge(std::int64_t utc_ns, const std::string& who,
                                      const std::string& reason) {
  if (status_.severity == Severity::ok) {
    return fail(Errc::invalid_argument,
                "the alarm is not active (state ok): nothing to acknowledge");
  }
  if (status_.acknowledged) {
    return fail(Errc::invalid_argument,
                "the alarm is acknowledged already (by " + status_.acknowledged_by + ")");
  }
  Change c;
  c.kind = ChangeKind::acknowledged;
  c.previous = status_.state();
  c.value = status_.value.value_or(0.0);
  c.limit = current_limit();
  c.utc_ns = utc_ns;
  status_.acknowledged = true;
  status_.acknowledged_by = who;
  status_.reason = reason;
  status_.since_utc_ns = utc_ns;
  acked_severity_ = status_.severity;
  c.state = status_.state();
  return c;
}

void Evaluator::restore(const AlarmStatus& status) {
  status_ = status;
  acked_severity_ = status.acknowledged ? status.severity : Severity::ok;
  for (auto& s : up_since_) s.reset();
  down_since_.reset();
  last_value_.reset();
}

}  // namespace plumb::alarms
