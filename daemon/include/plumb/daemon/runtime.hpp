// SPDX-License-Identifier: Apache-2.0
// plumbd's runtime: buses and pollers from the configuration, the reading pipeline, the
// storage writer, tower values, health for systemd, reload and orderly stop.
//
// Threads: one per bus (BusPoller), one storage writer, and one pipeline thread that drains
// the pollers' queues, corrects readings and hands samples to the writer. None of them waits
// on another: queues between them are bounded and non-blocking for the producer. The
// pipeline thread sleeps until a poller announces a burst of readings (one Wakeup shared by
// every poller), so it wakes once per burst and never on a timer (issue 12 "Wake-ups").
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "plumb/config/config.hpp"
#include "plumb/daemon/bus_factory.hpp"
#include "plumb/daemon/pipeline.hpp"
#include "plumb/daemon/reload_outcome.hpp"
#include "plumb/daemon/uplink_status.hpp"
#include "plumb/poller/bus_poller.hpp"
#include "plumb/result.hpp"
#include "plumb/storage/writer.hpp"

namespace plumb::daemon {

class AlarmMonitor;  // src/alarm_monitor.hpp (docs/alarms.md)

struct SensorView {
  std::string id;
  std::string bus;
  std::string level;
  std::string state;  // ok, degraded, faulted, unsupported
  std::string last_error;
  std::int64_t calibration_id = 0;
  std::optional<storage::Sample> latest;  // last sample handed to storage
  std::uint64_t readings = 0;             // since the daemon started (kept across reloads)
  std::uint64_t failures = 0;
  // The database was found corrupt and started anew, and this sensor's calibration did not
  // come back from the export (docs/storage.md §6): not an ordinary "no calibration".
  bool uncalibrated_after_recovery = false;
};

struct Health {
  std::size_t sensors = 0, ok = 0, degraded = 0, faulted = 0;
  std::uint64_t samples_accepted = 0, samples_committed = 0, samples_dropped = 0;
  std::string storage_state;
  std::string storage_error;
  bool scheduler_alive = true;  // every poller and the pipeline ticked recently
  bool writer_alive = true;     // the writer commits (or has nothing to commit)
  // The kernel reports the wall clock unsynchronised (adjtimex; samples then carry
  // kQualityClockUnsynced), as last read; since when (utc_ns, 0 = synchronised).
  bool clock_unsynchronised = false;
  std::int64_t clock_unsynchronised_since_utc_ns = 0;
  // Set when storage started a new database after a corrupt one (this run).
  std::optional<storage::RecoveryReport> recovery;
  std::vector<std::string> uncalibrated_after_recovery;  // sensor ids
  // Flash wear (docs/storage.md §9): the process's write_bytes (/proc/self/io: bytes it
  // caused to be written to the block device) since start, the rate per day over that time,
  // and, with [storage] card_endurance_tbw, the card life that rate projects (0 = unknown).
  std::uint64_t write_bytes = 0;
  double write_bytes_per_day = 0;
  double card_life_years = 0;
  [[nodiscard]] std::string summary() const;  // one line, for STATUS= and logs
};

struct RuntimeOptions {
  std::int64_t tower_period_ms = 1000;  // tower values (live view) at most this often
  // Tower values are stored at most this often (docs/storage.md §3, flash wear): they are
  // derived from the stored samples and can be recomputed; the live view is not affected.
  std::int64_t tower_store_period_ms = 60'000;
  // How long the kernel's clock-sync state (adjtimex) is trusted before it is read again;
  // read only when readings are processed, so it costs no wake-up of its own.
  std::int64_t clock_sync_check_ms = 10'000;
  std::int64_t stall_limit_ms = 10'000;  // a thread silent this long is not alive
  // Opens the [bus.gpio] lines; empty: libgpiod (tests pass one returning FakeOutputLine).
  GpioLineOpener open_gpio_line;
  // Time and sleep of the pipeline thread, the pollers and the storage writer (its durability
  // window, rollup, retention and back-off timers; plumb/clock.hpp); null: real.
  Clock* clock = nullptr;
  // Reads the kernel's clock-sync state: true = unsynchronised; null: adjtimex
  // (utc_clock_unsynchronised, clock.hpp). Tests pass their own.
  std::function<bool()> clock_unsynchronised;
};

class Runtime {
 public:
  // Starts storage, buses and pollers. Fails only on what the daemon cannot run without (a
  // bus the drivers reject); sensors that do not answer are polled and reported, and storage
  // faults are buffered and retried.
  static Result<std::unique_ptr<Runtime>> start(config::Config cfg, RuntimeOptions options = {});
  ~Runtime();
  Runtime(const Runtime&) = delete;
  Runtime& operator=(const Runtime&) = delete;

  // Applies an already validated configuration: pollers are rebuilt, queued samples are kept
  // (the writer is restarted only when the storage path changes, after a flush).
  Status reload(config::Config cfg);
  // Stops polling, hands every remaining reading to storage, commits, stops the writer.
  void stop();

  // Makes `calibration` the one new readings of sensor_id are corrected with (calib.apply,
  // calib.rollback over the socket; the caller has stored and activated it first).
  Status set_calibration(const std::string& sensor_id, const ActiveCalibration& calibration);

  [[nodiscard]] Health health() const;
  [[nodiscard]] std::vector<SensorView> sensors() const;
  [[nodiscard]] std::optional<TowerSnapshot> tower() const;
  [[nodiscard]] const config::Config& config() const { return cfg_; }
  storage::Writer& writer() { return *writer_; }
  // For threads other than the main one (socket workers, the reprocess job): runs fn with the
  // writer while reload cannot replace it; false when there is none (stopping).
  bool with_writer(const std::function<void(storage::Writer&)>& fn);

  // The power-fail input changed (PowerFailWatch, docs/storage.md §3): asserted, the writer
  // commits everything buffered and syncs at once, then every item as it arrives; released,
  // the durability window applies again. Stored as a power_fail / power_restored event. The
  // state survives a reload that replaces the writer. Main thread.
  void power_fail(bool asserted, const std::string& detail);

  // The MQTT uplink's state for the status reply (docs/uplink.md); "disabled" without one.
  UplinkStatusBoard& uplink_status() noexcept { return uplink_status_; }
  // The alarms (docs/alarms.md); null only while stopping.
  AlarmMonitor* alarms() noexcept { return alarms_.get(); }
  // The outcome of the last reload, applied or refused (main thread: main.cpp notes it after
  // each reload, `status` shows it).
  void note_reload(ReloadOutcome outcome) { last_reload_ = std::move(outcome); }
  [[nodiscard]] const std::optional<ReloadOutcome>& last_reload() const { return last_reload_; }

  // Test hook: makes the pipeline thread stop ticking (a stalled scheduler) so that a test can
  // show the watchdog is no longer fed.
  void stall_for_test() { stall_.store(true); }

 private:
  explicit Runtime(config::Config cfg, RuntimeOptions options);  // runtime.cpp
  Status start_writer();
  Status start_pollers(const std::vector<poller::SensorCarry>& carry = {});
  [[nodiscard]] std::vector<poller::SensorCarry> carry_for(const config::Config& next) const;
  void stop_pollers();
  // From a read connection; nullopt when the database cannot be read.
  std::optional<std::map<std::string, ActiveCalibration>> load_calibrations();
  // The calibrations new readings should use: the writer's view when it has opened the
  // database, else what a read connection finds, else none.
  std::map<std::string, ActiveCalibration> current_calibrations();
  // The writer's on_open hook: installs the stored active calibrations in the pipeline and
  // returns the re-correction of samples buffered meanwhile.
  std::function<void(storage::Sample&)> on_storage_open(
      const std::vector<storage::Calibration>& active);
  void pipeline_loop();
  void drain_once();
  void record_sensor_infos();

  config::Config cfg_;
  RuntimeOptions opt_;
  std::unique_ptr<storage::Writer> writer_;
  std::mutex writer_mu_;  // held by with_writer() and while writer_ is replaced or reset
  // GPIO lines of the buses: declared before the pollers, which borrow them.
  std::vector<std::unique_ptr<drivers::OutputLine>> gpio_lines_;
  std::vector<std::unique_ptr<poller::BusPoller>> pollers_;
  std::vector<std::string> poller_bus_;  // bus name of each poller

  mutable std::mutex mu_;  // guards pipeline_, views_, tower_
  std::optional<Pipeline> pipeline_;
  std::map<std::string, SensorView> views_;
  std::optional<TowerSnapshot> tower_;
  MonoTime last_tower_{};
  // The active calibrations as the writer last read them (plus changes since); valid once
  // stored_calibrations_known_ (the writer opened the database).
  std::map<std::string, ActiveCalibration> stored_calibrations_;
  bool stored_calibrations_known_ = false;

  Clock* clock_ = nullptr;
  Wakeup output_ready_;  // pollers -> pipeline thread: readings queued, or stop
  MonoTime sync_checked_{};
  bool unsynced_ = false;
  bool sync_known_ = false;  // unsynced_ has been read once (an event only on a change)
  std::int64_t unsynced_since_utc_ns_ = 0;
  MonoTime last_tower_store_{};
  std::uint64_t start_write_bytes_ = 0;  // /proc/self/io write_bytes at start
  MonoTime start_{};

  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> pipeline_idle_{false};  // blocked waiting for readings: not stalled
  std::atomic<bool> stall_{false};
  bool power_failing_ = false;  // guarded by writer_mu_
  std::atomic<MonoTime> pipeline_tick_{};
  std::atomic<std::uint64_t> samples_dropped_{0};
  std::optional<ReloadOutcome> last_reload_;
  UplinkStatusBoard uplink_status_;
  // Declared last: destroyed first (its hook's worker reports through with_writer).
  std::unique_ptr<AlarmMonitor> alarms_;
};

}  // namespace plumb::daemon
