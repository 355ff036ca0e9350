// SPDX-License-Identifier: Apache-2.0
// BusPoller's power cycling: a sensor that keeps failing has its power line switched off,
// on again after off_ms, and polled again after settle_ms, at most once per min_interval_ms
// (bus_poller.hpp; the keys power_cycle_after, power_off_ms and friends in
// config/plumbd.example.toml).
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <chrono>

#include "bus_poller_internal.hpp"

namespace plumb::poller {
namespace {
using namespace std::chrono_literals;

// A power line that refused a change is tried again after this.
constexpr Millis kPowerRetry = 1000ms;

}  // namespace

bool BusPoller::run_power(MonoTime now) {
  for (auto& w : switches_) {
    if (w.phase == Switch::Phase::idle || now < w.phase_end) continue;
    const std::string name(w.plan.line->name());
    if (w.phase == Switch::Phase::off) {
      if (auto r = w.plan.line->set(true); !r) {
        w.phase_end = now + kPowerRetry;
        emit(EventKind::power_cycle, name, SensorState::ok, SensorState::ok,
             fmt::format("power on failed: {}; retrying in {} ms", r.error().message,
                         kPowerRetry.count()));
        return true;
      }
      w.phase = Switch::Phase::settling;
      w.phase_end = clock_->now() + Millis(w.plan.settle_ms);
      emit(EventKind::power_cycle, name, SensorState::ok, SensorState::ok,
           fmt::format("power on; settling {} ms", w.plan.settle_ms));
      return true;
    }
    w.phase = Switch::Phase::idle;
    const auto index = static_cast<std::size_t>(&w - switches_.data());
    for (auto& s : sensors_) {
      if (s.plan.power_switch != index) continue;
      s.st.next_due = now;
      s.backoff = Nanos(0);
      s.validator.reset();
    }
    emit(EventKind::power_cycle, name, SensorState::ok, SensorState::ok,
         "settled; polling its sensors again");
    return true;
  }
  return false;
}

void BusPoller::maybe_power_cycle(Sensor& s, MonoTime now) {
  if (!s.plan.power_switch) return;
  Switch& w = switches_[*s.plan.power_switch];
  if (w.phase != Switch::Phase::idle || s.failures_since_cycle < w.plan.cycle_after_failures)
    return;
  const std::string name(w.plan.line->name());
  if (w.last_cycle && now - *w.last_cycle < Millis(w.plan.min_interval_ms)) {
    if (!w.refusal_reported)
      emit(EventKind::power_cycle, name, s.st.state, s.st.state,
           fmt::format("cycle for {} refused: last one {} ms ago, limit one per {} ms", s.st.id,
                       std::chrono::duration_cast<Millis>(now - *w.last_cycle).count(),
                       w.plan.min_interval_ms));
    w.refusal_reported = true;
    return;
  }
  w.last_cycle = now;
  w.refusal_reported = false;
  const int failures = s.failures_since_cycle;
  const auto index = *s.plan.power_switch;
  for (auto& other : sensors_) {
    if (other.plan.power_switch != index) continue;
    other.failures_since_cycle = 0;
    other.retry_pending = false;
  }
  if (auto r = w.plan.line->set(false); !r) {
    emit(EventKind::power_cycle, name, s.st.state, s.st.state,
         fmt::format("power off for {} failed: {}", s.st.id, r.error().message));
    return;
  }
  ++s.st.power_cycles;
  w.phase = Switch::Phase::off;
  // Timed from the change itself, so the line is off for at least off_ms.
  w.phase_end = clock_->now() + Millis(w.plan.off_ms);
  spdlog::warn("{}: power-cycling {} for {} after {} consecutive failures", opt_.name, name,
               s.st.id, failures);
  emit(EventKind::power_cycle, name, s.st.state, s.st.state,
       fmt::format("power off for {} after {} consecutive failures; on in {} ms", s.st.id, failures,
                   w.plan.off_ms));
}

}  // namespace plumb::poller
