// SPDX-License-Identifier: Apache-2.0
// BusPoller: the per-bus schedule and the output queues (a sensor's failure state machine:
// sensor_state.cpp; power cycling: power_cycle.cpp; the output group: output_group.cpp).
#include "plumb/poller/bus_poller.hpp"

#include <fmt/format.h>
#include <pthread.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <limits>
#include <map>
#include <mutex>

#include "bus_poller_internal.hpp"
#include "plumb/drivers/paced_bus.hpp"
#include "plumb/time.hpp"

namespace plumb::poller {

namespace {
using namespace std::chrono_literals;

constexpr MonoTime kNever = MonoTime::max();
// A driver returning this much after its deadline has overrun it (scheduling noise below).
constexpr Nanos kOverrunSlack = 2ms;

// The longest pause a bus may keep (config: inter_request_pause_ms <= 10,000).
constexpr Nanos kMaxPause = 10'000ms;

// When the bus may send its next request (drivers::PacedBus: the pause after the last
// transaction); MonoTime{} for a bus that keeps no pause. A ready time further ahead than any pause
// comes from another clock (a real driver under a test's VirtualClock): it is ignored, and
// the driver keeps the pause itself.
MonoTime bus_ready_at(const drivers::Bus& bus, MonoTime now) noexcept {
  const auto* paced = dynamic_cast<const drivers::PacedBus*>(&bus);
  if (paced == nullptr) return MonoTime{};
  const MonoTime ready = paced->ready_at();
  return ready - now > kMaxPause ? MonoTime{} : ready;
}
}  // namespace

Result<std::unique_ptr<BusPoller>> BusPoller::create(std::unique_ptr<drivers::Bus> bus,
                                                     PollerOptions options,
                                                     std::vector<SensorPlan> sensors) {
  if (!bus) return fail(Errc::invalid_argument, "poller: no bus");
  if (options.transaction_deadline_ms <= 0)
    return fail(Errc::invalid_argument, "poller: transaction_deadline_ms must be > 0");
  if (options.degraded_after < 1 || options.faulted_after < options.degraded_after)
    return fail(Errc::invalid_argument,
                "poller: need 1 <= degraded_after <= faulted_after consecutive failures");
  if (options.backoff_initial_ms <= 0 || options.backoff_max_ms < options.backoff_initial_ms)
    return fail(Errc::invalid_argument, "poller: need 0 < backoff_initial_ms <= backoff_max_ms");
  if (options.retries_per_cycle < 0)
    return fail(Errc::invalid_argument, "poller: retries_per_cycle must be >= 0");
  for (std::size_t i = 0; i < options.power_switches.size(); ++i) {
    const auto& p = options.power_switches[i];
    if (p.line == nullptr || p.cycle_after_failures < 1 || p.off_ms < 0 || p.settle_ms < 0 ||
        p.min_interval_ms < 0)
      return fail(Errc::invalid_argument,
                  fmt::format("poller: power switch {} needs a line, cycle_after_failures >= 1 "
                              "and non-negative times",
                              i));
  }
  for (const auto& s : sensors) {
    if (s.bus_index >= bus->sensor_count())
      return fail(Errc::invalid_argument,
                  fmt::format("poller: sensor index {} but the bus has {} sensors", s.bus_index,
                              bus->sensor_count()));
    if (s.interval_ms < 0)
      return fail(Errc::invalid_argument,
                  fmt::format("poller: {}: negative interval", bus->sensor(s.bus_index).id));
    if (s.power_switch && *s.power_switch >= options.power_switches.size())
      return fail(Errc::invalid_argument,
                  fmt::format("poller: {}: no power switch {}", bus->sensor(s.bus_index).id,
                              *s.power_switch));
  }
  return std::unique_ptr<BusPoller>(
      new BusPoller(std::move(bus), std::move(options), std::move(sensors)));
}

// `sensors` is moved in by make(); a reference would be no cheaper.
BusPoller::BusPoller(std::unique_ptr<drivers::Bus> bus, PollerOptions options,
                     // NOLINTNEXTLINE(performance-unnecessary-value-param)
                     std::vector<SensorPlan> sensors)
    : bus_(std::move(bus)),
      opt_(std::move(options)),
      readings_(opt_.reading_queue_capacity),
      events_(opt_.event_queue_capacity),
      clock_(opt_.clock != nullptr ? opt_.clock : &real_clock()) {
  for (auto& plan : sensors) {
    Sensor s;
    s.st.id = bus_->sensor(plan.bus_index).id;
    s.interval = Millis(plan.interval_ms);
    s.validator = ReadingValidator(plan.limits);
    s.plan = plan;
    sensors_.push_back(std::move(s));
  }
  for (const auto& p : opt_.power_switches) {
    Switch w;
    w.plan = p;
    switches_.push_back(w);
  }
}

BusPoller::~BusPoller() { stop(); }

void BusPoller::start() {
  if (thread_.joinable()) return;
  stop_ = false;
  thread_ = std::thread([this] { run_thread(); });
}

void BusPoller::request_stop() {
  stop_ = true;
  wake_.notify();
}

void BusPoller::stop() {
  request_stop();
  if (thread_.joinable()) thread_.join();
}

void BusPoller::carry_over(const std::vector<SensorCarry>& previous) {
  std::lock_guard lock(mu_);
  for (auto& s : sensors_) {
    const auto it = std::find_if(previous.begin(), previous.end(),
                                 [&](const SensorCarry& c) { return c.status.id == s.st.id; });
    if (it == previous.end()) continue;
    const SensorStatus& old = it->status;
    s.st.attempts = old.attempts;
    s.st.failures = old.failures;
    s.st.readings = old.readings;
    s.st.flagged = old.flagged;
    s.st.power_cycles = old.power_cycles;
    if (!it->keep_schedule || old.next_due == MonoTime{}) continue;
    s.st.next_due = old.next_due;
    s.st.state = old.state;
    s.st.consecutive_failures = old.consecutive_failures;
    s.st.last_error = old.last_error;
    s.st.backoff_ms = old.backoff_ms;
    s.backoff = Millis(old.backoff_ms);
    s.carried_schedule = true;
  }
}

void BusPoller::run_thread() {
  // Named for top -H and the wake-up figures of bench/gateway (at most 15 characters).
  const std::string name = ("bus:" + opt_.name).substr(0, 15);
  pthread_setname_np(pthread_self(), name.c_str());
  Wakeup* const out = opt_.output_ready;
  if (out != nullptr) detail::output_join(out);
  while (!stop_) {
    const MonoTime next = run_once(clock_->now());
    const MonoTime now = clock_->now();
    // Going to sleep at the end of a burst, not for the bus's pause inside one.
    const bool burst_end = next > now && next != bus_ready_at(*bus_, now);
    if (out != nullptr) {
      const std::uint64_t pushed = readings_.pushed() + events_.pushed();
      const bool new_output = pushed != output_notified_;
      output_notified_ = pushed;
      if (detail::output_note(out, new_output, burst_end, now)) out->notify();
    }
    if (next <= now) continue;
    if (stop_) break;
    clock_->wait_until(std::min<MonoTime>(next, now + 3600s), wake_);
    if (out != nullptr && burst_end) detail::output_awake(out);
  }
  if (out != nullptr) detail::output_leave(out);
}

MonoTime BusPoller::earliest_due(std::size_t except) const {
  MonoTime t = kNever;
  for (std::size_t i = 0; i < sensors_.size(); ++i) {
    const auto& s = sensors_[i];
    if (i == except) continue;
    if (s.plan.power_switch && switches_[*s.plan.power_switch].phase != Switch::Phase::idle)
      continue;
    t = std::min(t, s.st.next_due);
  }
  for (const auto& w : switches_)
    if (w.phase != Switch::Phase::idle) t = std::min(t, w.phase_end);
  return t;
}

MonoTime BusPoller::run_once(MonoTime now) {
  std::unique_lock lock(mu_);
  if (!scheduled_) {
    // The schedule starts at the first run: every sensor is due at once, in order, except
    // one whose schedule a reload carried over (carry_over).
    for (auto& s : sensors_)
      if (!s.carried_schedule) s.st.next_due = now;
    scheduled_ = true;
  }
  if (run_power(now)) return now;

  const auto eligible = [this](const Sensor& s) {
    return !s.plan.power_switch || switches_[*s.plan.power_switch].phase == Switch::Phase::idle;
  };
  // The due sensor that has waited longest goes first (ties: configuration order).
  std::optional<std::size_t> best;
  for (std::size_t i = 0; i < sensors_.size(); ++i) {
    if (!eligible(sensors_[i])) continue;
    if (!best || sensors_[i].st.next_due < sensors_[*best].st.next_due) best = i;
  }
  // The bus's silence after the last transaction (inter_request_pause_ms, docs/devices.md
  // "Between transactions") is waited for here, in the poller's one sleep, rather than in a
  // second sleep inside the driver's poll(); the transaction deadline starts after it.
  const MonoTime ready = bus_ready_at(*bus_, now);
  if (best && sensors_[*best].st.next_due <= now) {
    if (ready > now) {
      return ready;
    }
    lock.unlock();
    attempt(*best, now, false);
    return clock_->now();
  }
  // End of the cycle: a retry only in a slot where it cannot delay anyone.
  const Nanos deadline = Millis(opt_.transaction_deadline_ms);
  const MonoTime next = earliest_due(sensors_.size());
  for (std::size_t i = 0; i < sensors_.size(); ++i) {
    const auto& s = sensors_[i];
    if (!s.retry_pending || !eligible(s)) continue;
    if (std::max(now, ready) + deadline <= next) {
      if (ready > now) {
        return ready;
      }
      lock.unlock();
      attempt(i, now, true);
      return clock_->now();
    }
  }
  return next;
}

void BusPoller::attempt(std::size_t index, MonoTime now, bool retry) {
  const MonoTime deadline = now + Millis(opt_.transaction_deadline_ms);
  std::size_t bus_index = 0;
  {
    std::lock_guard lock(mu_);
    Sensor& s = sensors_[index];
    ++s.st.attempts;
    ++stats_.transactions;
    if (retry) {
      ++stats_.retries;
      --s.retries_left;
      s.retry_pending = false;
    } else {
      s.retries_left = opt_.retries_per_cycle;
      s.retry_pending = false;
    }
    bus_index = s.plan.bus_index;
  }
  // The bus is used by this thread only; the lock is not held across the transaction.
  auto r = bus_->poll(bus_index, deadline);
  const MonoTime end = clock_->now();

  std::lock_guard lock(mu_);
  Sensor& s = sensors_[index];
  if (end > deadline + kOverrunSlack) {
    ++stats_.deadline_overruns;
    emit(EventKind::deadline_overrun, s.st.id, s.st.state, s.st.state,
         fmt::format("transaction took {:.1f} ms, deadline {} ms",
                     std::chrono::duration<double, std::milli>(end - now).count(),
                     opt_.transaction_deadline_ms));
  }
  const MonoTime prev_due = s.st.next_due;
  if (r)
    on_success(s, std::move(*r), end);
  else
    on_failure(s, r.error(), end, retry);

  if (s.st.state == SensorState::faulted) {
    // on_failure set the back-off; a success cannot leave the sensor faulted.
    s.st.next_due = end + s.backoff;
    s.retry_pending = false;
  } else if (!retry) {
    MonoTime next = prev_due + s.interval;
    if (next < end) next = end;  // fell behind: poll again at once, never in a burst
    s.st.next_due = next;
  }
  s.st.backoff_ms = std::chrono::duration_cast<Millis>(s.backoff).count();
  maybe_power_cycle(s, end);
}

void BusPoller::push_reading(RawReading r) {
  if (readings_.try_push(std::move(r))) {
    if (overflowing_) {
      overflowing_ = false;
      const std::uint64_t dropped = readings_.dropped();
      emit(EventKind::queue_overflow, opt_.name, SensorState::ok, SensorState::ok,
           fmt::format("reading queue accepts again; {} readings dropped",
                       dropped - dropped_reported_));
      dropped_reported_ = dropped;
    }
    return;
  }
  stats_.readings_dropped = readings_.dropped();
  if (!overflowing_) {
    overflowing_ = true;
    spdlog::warn("{}: reading queue full ({}); dropping readings", opt_.name, readings_.capacity());
    emit(EventKind::queue_overflow, opt_.name, SensorState::ok, SensorState::ok,
         fmt::format("reading queue full (capacity {}); dropping readings", readings_.capacity()));
  }
}

void BusPoller::emit(EventKind kind, const std::string& source, SensorState from, SensorState to,
                     std::string reason) {
  PollerEvent e{kind, source, clock_->stamp(), from, to, std::move(reason)};
  if (!events_.try_push(std::move(e))) stats_.events_dropped = events_.dropped();
}

std::vector<SensorStatus> BusPoller::status() const {
  std::lock_guard lock(mu_);
  std::vector<SensorStatus> out;
  out.reserve(sensors_.size());
  for (const auto& s : sensors_) out.push_back(s.st);
  return out;
}

PollerStats BusPoller::stats() const {
  std::lock_guard lock(mu_);
  PollerStats s = stats_;
  s.readings_dropped = readings_.dropped();
  s.events_dropped = events_.dropped();
  return s;
}

}  // namespace plumb::poller
