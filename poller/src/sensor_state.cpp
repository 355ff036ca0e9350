// SPDX-License-Identifier: Apache-2.0
// BusPoller's per-sensor failure state machine (docs/protocol.md, "What the states are"):
// a good reading returns the sensor to ok; driver errors and flagged values count as
// failures, degraded after degraded_after in a row and faulted after faulted_after (at once
// for a device set up otherwise than its driver reads it), with a doubling back-off while
// faulted.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <string>

#include "bus_poller_internal.hpp"

namespace plumb::poller {

void BusPoller::on_success(Sensor& s, RawReading r, MonoTime end) {
  if (r.sensor_id.empty()) r.sensor_id = s.st.id;
  const Verdict v = s.validator.check(r);
  if (v == Verdict::rebaselined)
    emit(EventKind::rebaseline, s.st.id, s.st.state, s.st.state,
         fmt::format("sustained step accepted as the new level: x {:.4f} deg, y {:.4f} deg",
                     r.x_deg, r.y_deg));
  const bool bad_value = (r.quality & (kQualityOutOfRange | kQualityNonFinite)) != 0;
  if (bad_value) {
    // Delivered flagged (storage keeps it) and counted as a failure of the sensor.
    ++s.st.flagged;
    const std::string why =
        (r.quality & kQualityNonFinite) != 0
            ? "non-finite value"
            : fmt::format("x {:.4f} / y {:.4f} deg outside [{}, {}] deg", r.x_deg, r.y_deg,
                          s.plan.limits.min_deg, s.plan.limits.max_deg);
    push_reading(std::move(r));
    on_failure(s, drivers::DriverError{drivers::DriverErrc::out_of_range, why, 0}, end, true);
    return;
  }
  if ((r.quality & kQualityJump) != 0) ++s.st.flagged;
  if (s.st.state != SensorState::ok) {
    r.quality |= kQualityRecovered;
    set_state(s, SensorState::ok,
              fmt::format("recovered after {} consecutive failures", s.st.consecutive_failures));
  }
  s.st.consecutive_failures = 0;
  s.failures_since_cycle = 0;
  s.backoff = Nanos(0);
  ++s.st.readings;
  push_reading(std::move(r));
}

void BusPoller::on_failure(Sensor& s, const drivers::DriverError& e, MonoTime /*end*/, bool retry) {
  ++s.st.consecutive_failures;
  ++s.failures_since_cycle;
  ++s.st.failures;
  s.st.last_error = fmt::format("{}: {}", drivers::to_string(e.code), e.message);
  SensorState to = s.st.state;
  // A device set up otherwise than its driver reads it (device_setup: mode/unit registers)
  // is no transient: faulted at once, retried with the back-off until someone fixes it.
  if (s.st.consecutive_failures >= opt_.faulted_after ||
      e.code == drivers::DriverErrc::device_setup)
    to = SensorState::faulted;
  else if (s.st.consecutive_failures >= opt_.degraded_after)
    to = SensorState::degraded;
  if (to == SensorState::faulted) {
    // Entering faulted starts the back-off; each further failure doubles it, bounded.
    s.backoff = s.st.state != SensorState::faulted || s.backoff == Nanos(0)
                    ? Nanos(Millis(opt_.backoff_initial_ms))
                    : std::min<Nanos>(2 * s.backoff, Millis(opt_.backoff_max_ms));
  }
  if (to != s.st.state)
    set_state(s, to,
              fmt::format("{} consecutive failures; last: {}", s.st.consecutive_failures,
                          s.st.last_error));
  s.retry_pending = to != SensorState::faulted && s.retries_left > 0;
  (void)retry;
}

void BusPoller::set_state(Sensor& s, SensorState to, const std::string& reason) {
  const SensorState from = s.st.state;
  s.st.state = to;
  if (to == SensorState::ok)
    spdlog::info("{}: {}: {} -> {}: {}", opt_.name, s.st.id, to_string(from), to_string(to),
                 reason);
  else
    spdlog::warn("{}: {}: {} -> {}: {}", opt_.name, s.st.id, to_string(from), to_string(to),
                 reason);
  emit(EventKind::state_change, s.st.id, from, to, reason);
}

}  // namespace plumb::poller
