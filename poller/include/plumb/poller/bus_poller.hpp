// SPDX-License-Identifier: Apache-2.0
// BusPoller: schedules the sensors of one bus, bounds failing ones, validates and queues.
//
// One poller per bus (issue 5). An RS-485 bus is half duplex, so the poller runs one
// transaction at a time on its own thread; separate buses get separate pollers.
//
// Scheduling (CLOCK_MONOTONIC only, docs/conventions.md §1):
// - each sensor has its own interval; its due times are anchored (due += interval), so a
//   late poll does not shift the later ones;
// - the due sensor with the earliest due time is polled next, with a whole-transaction
//   deadline of transaction_deadline_ms (the driver's byte timeout restarts per byte, the
//   deadline does not);
// - a failed attempt is retried only in an idle slot at the end of the cycle: a retry starts
//   only if it would finish (one deadline) before any other sensor falls due. A failing
//   sensor therefore delays a healthy neighbour by at most one deadline per cycle;
// - consecutive failures move a sensor ok -> degraded -> faulted; a faulted sensor is tried
//   only after an exponential, bounded back-off, and one good reading makes it ok again;
//   a device_setup failure (a device in another mode or unit, docs/devices.md) faults the
//   sensor at once;
// - after power_cycle_after consecutive failures the sensor's power switch (if any) is
//   cycled: off, off_ms, on, settle_ms, then the sensor is polled again; cycles of one switch
//   are at least min_interval_ms apart. The bus keeps serving the other sensors meanwhile.
//
// Readings (validated: validation.hpp) and events leave through bounded queues that never
// block the bus; overflow is counted and reported as an event.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "plumb/clock.hpp"
#include "plumb/drivers/driver.hpp"
#include "plumb/drivers/gpio.hpp"
#include "plumb/poller/bounded_queue.hpp"
#include "plumb/poller/validation.hpp"
#include "plumb/reading.hpp"
#include "plumb/result.hpp"

namespace plumb::poller {

enum class SensorState : std::uint8_t { ok, degraded, faulted };
const char* to_string(SensorState s) noexcept;

enum class EventKind : std::uint8_t {
  state_change,      // from -> to, reason = the error or "recovered"
  power_cycle,       // a power switch went off / on / settled, or a cycle was refused
  queue_overflow,    // the reading queue was full; reason says how many were dropped
  rebaseline,        // a sustained jump was accepted as the sensor's new level
  deadline_overrun,  // the driver returned after the transaction deadline
};
const char* to_string(EventKind k) noexcept;

struct PollerEvent {
  EventKind kind = EventKind::state_change;
  std::string source;  // sensor id, or power switch name
  Timestamp time;
  SensorState from = SensorState::ok;
  SensorState to = SensorState::ok;
  std::string reason;
};

// A power switch (GPIO load switch) feeding one sensor or a whole bus.
struct PowerSwitchPlan {
  drivers::OutputLine* line = nullptr;  // borrowed; outlives the poller
  int cycle_after_failures = 5;         // consecutive failures of a sensor behind it
  std::int64_t off_ms = 2000;
  std::int64_t settle_ms = 3000;           // after power-on, before the next poll
  std::int64_t min_interval_ms = 600'000;  // limit: at most one cycle per interval
};

// One sensor as the poller schedules it; bus_index is the Bus::add_sensor index.
struct SensorPlan {
  std::size_t bus_index = 0;
  std::int64_t interval_ms = 1000;
  ValidationLimits limits;
  std::optional<std::size_t> power_switch;  // index into PollerOptions::power_switches
};

struct PollerOptions {
  std::string name = "bus";                    // for logs
  std::int64_t transaction_deadline_ms = 300;  // whole transaction, incl. every byte
  int degraded_after = 1;                      // consecutive failures
  int faulted_after = 5;
  int retries_per_cycle = 1;               // idle-slot retries of a failed attempt
  std::int64_t backoff_initial_ms = 1000;  // faulted: first retry after this
  std::int64_t backoff_max_ms = 60'000;    // doubling, bounded by this
  std::size_t reading_queue_capacity = 1024;
  std::size_t event_queue_capacity = 256;
  std::vector<PowerSwitchPlan> power_switches;
  // Time and the thread's sleep (plumb/clock.hpp); null: the real CLOCK_MONOTONIC clock.
  // Tests pass a VirtualClock, which the bus driver then has to use as well.
  Clock* clock = nullptr;
  // Notified when the poller has queued output and ends its burst, so that a consumer waits
  // instead of polling the queues; pollers sharing it notify once per round (the last burst
  // to end; output waits <= 1 s for a busy one). Borrowed; outlives the poller.
  Wakeup* output_ready = nullptr;
};

struct SensorStatus {
  std::string id;
  SensorState state = SensorState::ok;
  int consecutive_failures = 0;
  MonoTime next_due{};  // MonoTime{}: not scheduled yet (before the first run_once)
  std::int64_t backoff_ms = 0;
  std::uint64_t attempts = 0;
  std::uint64_t failures = 0;
  std::uint64_t readings = 0;
  std::uint64_t flagged = 0;
  std::uint64_t power_cycles = 0;
  std::string last_error;
};

// What a sensor keeps across a reload (the daemon rebuilds its pollers on SIGHUP): its
// counters always; its schedule (next due time), state, failure count and back-off only when
// its own settings did not change (keep_schedule), so that a reload does not make every
// sensor due at once (issue 17 item 8).
struct SensorCarry {
  SensorStatus status;
  bool keep_schedule = false;
};

struct PollerStats {
  std::uint64_t transactions = 0;
  std::uint64_t retries = 0;
  std::uint64_t deadline_overruns = 0;
  std::uint64_t readings_dropped = 0;  // reading queue overflow
  std::uint64_t events_dropped = 0;    // event queue overflow
};

class BusPoller {
 public:
  // Validates the plans (indices, intervals, switches). The bus may be closed: the first
  // poll opens it.
  static Result<std::unique_ptr<BusPoller>> create(std::unique_ptr<drivers::Bus> bus,
                                                   PollerOptions options,
                                                   std::vector<SensorPlan> sensors);
  ~BusPoller();
  BusPoller(const BusPoller&) = delete;
  BusPoller& operator=(const BusPoller&) = delete;

  // Before start(): takes over what the previous poller of a reload knew about sensors of the
  // same id (SensorCarry). Sensors without an entry start due at once.
  void carry_over(const std::vector<SensorCarry>& previous);

  // Runs the schedule on an own thread until stop().
  void start();
  // Tells the thread to stop after its current transaction, without waiting for it (to stop
  // several pollers at once); stop() also joins the thread.
  void request_stop();
  void stop();

  // Single-threaded use (tests, benchmarks): does at most one transaction or power action
  // that is due at `now` and returns when the next one is due.
  MonoTime run_once(MonoTime now);

  BoundedQueue<RawReading>& readings() noexcept { return readings_; }
  BoundedQueue<PollerEvent>& events() noexcept { return events_; }

  [[nodiscard]] std::vector<SensorStatus> status() const;
  [[nodiscard]] PollerStats stats() const;
  [[nodiscard]] drivers::Bus& bus() noexcept { return *bus_; }

 private:
  struct Sensor;
  struct Switch;
  BusPoller(std::unique_ptr<drivers::Bus> bus, PollerOptions options,
            std::vector<SensorPlan> sensors);

  void run_thread();
  bool run_power(MonoTime now);
  void attempt(std::size_t s, MonoTime now, bool retry);
  void on_success(Sensor& s, RawReading r, MonoTime end);
  void on_failure(Sensor& s, const drivers::DriverError& e, MonoTime end, bool retry);
  void set_state(Sensor& s, SensorState to, const std::string& reason);
  void maybe_power_cycle(Sensor& s, MonoTime now);
  void push_reading(RawReading r);
  void emit(EventKind kind, const std::string& source, SensorState from, SensorState to,
            std::string reason);
  [[nodiscard]] MonoTime earliest_due(std::size_t except) const;

  std::unique_ptr<drivers::Bus> bus_;
  PollerOptions opt_;
  std::vector<Sensor> sensors_;
  std::vector<Switch> switches_;
  BoundedQueue<RawReading> readings_;
  BoundedQueue<PollerEvent> events_;
  std::uint64_t dropped_reported_ = 0;  // readings dropped already announced in an event
  bool overflowing_ = false;
  bool scheduled_ = false;  // the due times start at the first run_once

  mutable std::mutex mu_;  // guards status snapshots and stats against the reader
  PollerStats stats_;

  Clock* clock_;
  Wakeup wake_;
  std::atomic<bool> stop_{false};
  std::uint64_t output_notified_ = 0;  // readings + events pushed when output_ready was told
  std::thread thread_;
};

}  // namespace plumb::poller
