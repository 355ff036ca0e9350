// SPDX-License-Identifier: Apache-2.0
// A scripted drivers::Bus for the poller tests: sensors answer, time out or fail on command.
#pragma once

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <ctime>
#include <deque>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "plumb/clock.hpp"
#include "plumb/drivers/driver.hpp"
#include "plumb/drivers/paced_bus.hpp"
#include "plumb/time.hpp"

namespace plumb::poller::test {

enum class Mode : int { answer, timeout, error, nan, out_of_range };

struct Call {
  std::size_t index = 0;
  std::int64_t start_ns = 0;
  std::int64_t end_ns = 0;
  std::int64_t deadline_ns = 0;
  bool ok = false;
};

inline void sleep_until_mono(std::int64_t t) {
  timespec ts{static_cast<time_t>(t / kNsPerS), static_cast<long>(t % kNsPerS)};
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) != 0) {
  }
}

// Every sensor answers after latency_us unless its mode says otherwise. A timeout sleeps
// until the deadline, as a real driver waiting for a silent slave does. Time is the given
// clock's (the poller's): with a VirtualClock a transaction takes virtual time only.
class FakeBus final : public drivers::Bus, public drivers::PacedBus {
 public:
  explicit FakeBus(Clock* clock = nullptr) : clock_(clock != nullptr ? clock : &real_clock()) {}

  struct Sensor {
    drivers::SensorOptions options;
    std::atomic<Mode> mode{Mode::answer};
    std::atomic<std::int64_t> latency_us{500};
    std::atomic<double> x_deg{1.0};
    std::atomic<double> y_deg{-2.0};
  };

  std::string_view protocol() const noexcept override { return "fake"; }
  drivers::DriverResult<std::size_t> add_sensor(const drivers::SensorOptions& o) override {
    sensors_.emplace_back();
    sensors_.back().options = o;
    return sensors_.size() - 1;
  }
  std::size_t add(const std::string& id) {
    drivers::SensorOptions o;
    o.id = id;
    return *add_sensor(o);
  }
  std::size_t sensor_count() const noexcept override { return sensors_.size(); }
  const drivers::SensorOptions& sensor(std::size_t i) const override {
    return sensors_.at(i).options;
  }
  drivers::DriverStatus open() override {
    open_ = true;
    return {};
  }
  void close() noexcept override { open_ = false; }
  bool is_open() const noexcept override { return open_; }

  drivers::DriverResult<RawReading> poll(std::size_t i, MonoTime deadline) override {
    Call c{i, to_mono_ns(clock_->now()), 0, to_mono_ns(deadline), false};
    // A request before the bus's pause is over would break the silence between frames.
    if (c.start_ns < ready_.load()) early_calls_.fetch_add(1);
    auto& s = sensors_.at(i);
    const Mode m = s.mode.load();
    drivers::DriverResult<RawReading> out =
        drivers::driver_fail(drivers::DriverErrc::timeout, "no reply (scripted)");
    if (m == Mode::timeout) {
      sleep_until(deadline);
    } else if (m == Mode::error) {
      out = drivers::driver_fail(drivers::DriverErrc::checksum, "CRC mismatch (scripted)");
    } else {
      sleep_until(std::min(deadline, mono_time(c.start_ns) + Nanos(s.latency_us.load() * 1000)));
      RawReading r;
      r.sensor_id = s.options.id;
      r.time = clock_->stamp();
      r.x_deg = m == Mode::nan ? std::nan("") : m == Mode::out_of_range ? 200.0 : s.x_deg.load();
      r.y_deg = s.y_deg.load();
      out = r;
      c.ok = true;
    }
    c.end_ns = to_mono_ns(clock_->now());
    if (pause_us.load() > 0) ready_.store(c.end_ns + pause_us.load() * 1000);
    std::lock_guard lock(mu_);
    calls_.push_back(c);
    return out;
  }

  MonoTime ready_at() const noexcept override { return mono_time(ready_.load()); }

  // Silence the bus keeps after each transaction (drivers::BusOptions::inter_request_pause_ms);
  // a poll() before it is over counts in early_calls() instead of sleeping.
  std::atomic<std::int64_t> pause_us{0};
  std::uint64_t early_calls() const { return early_calls_.load(); }

  Sensor& at(std::size_t i) { return sensors_.at(i); }
  std::vector<Call> calls() const {
    std::lock_guard lock(mu_);
    return calls_;
  }
  std::vector<Call> calls_of(std::size_t i) const {
    std::vector<Call> out;
    for (const auto& c : calls())
      if (c.index == i) out.push_back(c);
    return out;
  }

 private:
  void sleep_until(MonoTime t) {
    while (clock_->now() < t) clock_->wait_until(t, sleep_);
  }
  Clock* clock_;
  Wakeup sleep_;
  std::deque<Sensor> sensors_;  // stable addresses (atomics are not movable)
  bool open_ = false;
  std::atomic<std::int64_t> ready_{0};
  std::atomic<std::uint64_t> early_calls_{0};
  mutable std::mutex mu_;
  std::vector<Call> calls_;
};

// Largest difference between consecutive call starts of one sensor.
inline std::int64_t worst_gap_ns(const std::vector<Call>& calls) {
  std::int64_t worst = 0;
  for (std::size_t k = 1; k < calls.size(); ++k)
    worst = std::max(worst, calls[k].start_ns - calls[k - 1].start_ns);
  return worst;
}

// Timing slack for bounds measured on a shared, loaded machine: at least floor_ms, and more
// when the same run shows the scheduler waking sleepers late (a scripted timeout that ended
// well past its deadline). The bound itself stays the issue's; only wake-up noise is added.
inline std::int64_t slack_ns(const std::vector<Call>& calls, std::int64_t floor_ms = 25) {
  std::int64_t late = 0;
  for (const auto& c : calls) late = std::max(late, c.end_ns - c.deadline_ns);
  return std::max(floor_ms * kNsPerMs, 10 * kNsPerMs + 2 * late);
}

// Stops a poller that runs in virtual time: a transaction in flight (the fake bus waiting on
// the clock) is let run to its end, since stop() joins the poller's thread. Nothing else
// moves the clock, so what the test measured before is unchanged.
template <class Poller>
void stop_in_virtual_time(Poller& poller, VirtualClock& clock) {
  poller.request_stop();  // the poller's own sleep ends now; only transactions wait on time
  std::atomic<bool> done{false};
  std::thread stopper([&] {
    poller.stop();
    done = true;
  });
  while (!done.load()) {
    if (clock.blocked() > 0 && clock.next_deadline() != Clock::kForever)
      clock.advance_to(clock.next_deadline());
    else
      std::this_thread::yield();
  }
  stopper.join();
}

inline void sleep_ms(std::int64_t ms) { sleep_until_mono(monotonic_ns() + ms * kNsPerMs); }

// Measures how late this process's threads are woken while a timing test runs: a thread
// sleeping 2 ms at a time records its worst oversleep. On a loaded CI machine (ctest -j,
// ASan) the whole process can stall for tens of ms; such a stall delays the poller and this
// probe alike, so it is added to a bound as noise, while the poller's own scheduling error
// (what the bound is about) is not excused.
class StallProbe {
 public:
  StallProbe()
      : thread_([this] {
          while (!stop_.load()) {
            const std::int64_t want = monotonic_ns() + 2 * kNsPerMs;
            sleep_until_mono(want);
            const std::int64_t late = monotonic_ns() - want;
            if (late > worst_.load()) worst_.store(late);
          }
        }) {}
  ~StallProbe() { stop(); }
  StallProbe(const StallProbe&) = delete;
  StallProbe& operator=(const StallProbe&) = delete;
  void stop() {
    stop_.store(true);
    if (thread_.joinable()) thread_.join();
  }
  std::int64_t worst_ns() const { return worst_.load(); }
  // Slack for a bound: at least floor_ms, and twice the worst stall seen (the stall may hit
  // both ends of a measured gap) plus 10 ms.
  std::int64_t slack_ns(std::int64_t floor_ms = 25) const {
    return std::max(floor_ms * kNsPerMs, 10 * kNsPerMs + 2 * worst_ns());
  }

 private:
  std::atomic<bool> stop_{false};
  std::atomic<std::int64_t> worst_{0};
  std::thread thread_;
};

}  // namespace plumb::poller::test
