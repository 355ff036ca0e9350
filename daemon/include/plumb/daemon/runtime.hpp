// plumbd's runtime: buses and pollers from the configuration, the reading pipeline, the
// storage writer, tower values, health for systemd, reload and orderly stop.
//
// Threads: one per bus (BusPoller), one storage writer, and one pipeline thread that drains
// the pollers' queues, corrects readings and hands samples to the writer. None of them waits
// on another: queues between them are bounded and non-blocking for the producer.
#pragma once

#include <atomic>
#include <functional>
#include <cstdint>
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
#include "plumb/poller/bus_poller.hpp"
#include "plumb/result.hpp"
#include "plumb/storage/writer.hpp"

namespace plumb::daemon {

struct SensorView {
  std::string id;
  std::string bus;
  std::string level;
  std::string state;  // ok, degraded, faulted, unsupported
  std::string last_error;
  std::int64_t calibration_id = 0;
  std::optional<storage::Sample> latest;  // last sample handed to storage
  std::uint64_t readings = 0;
  std::uint64_t failures = 0;
};

struct Health {
  std::size_t sensors = 0, ok = 0, degraded = 0, faulted = 0;
  std::uint64_t samples_accepted = 0, samples_committed = 0, samples_dropped = 0;
  std::string storage_state;
  std::string storage_error;
  bool scheduler_alive = true;  // every poller and the pipeline ticked recently
  bool writer_alive = true;     // the writer commits (or has nothing to commit)
  [[nodiscard]] std::string summary() const;  // one line, for STATUS= and logs
};

struct RuntimeOptions {
  std::int64_t pipeline_period_ms = 50;   // how often the pipeline drains the queues
  std::int64_t tower_period_ms = 1000;    // tower values at most this often
  std::int64_t stall_limit_ms = 10'000;   // a thread silent this long is not alive
  // Opens the [bus.gpio] lines; empty: libgpiod (tests pass one returning FakeOutputLine).
  GpioLineOpener open_gpio_line;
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

  // Test hook: makes the pipeline thread stop ticking (a stalled scheduler) so that a test can
  // show the watchdog is no longer fed.
  void stall_for_test() { stall_.store(true); }

 private:
  explicit Runtime(config::Config cfg, RuntimeOptions options)
      : cfg_(std::move(cfg)), opt_(options) {}
  Status start_writer();
  Status start_pollers();
  void stop_pollers();
  std::map<std::string, ActiveCalibration> load_calibrations();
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
  std::int64_t last_tower_mono_ns_ = 0;

  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> stall_{false};
  std::atomic<std::int64_t> pipeline_tick_mono_ns_{0};
  std::atomic<std::uint64_t> samples_dropped_{0};
};

}  // namespace plumb::daemon
