// SPDX-License-Identifier: Apache-2.0
// plumbd's runtime: starting and stopping the pollers, the pipeline thread and the storage
// writer (runtime.hpp; reload: runtime_reload.cpp; calibrations: runtime_calibrations.cpp;
// health and views: runtime_health.cpp).
#include "plumb/daemon/runtime.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <pthread.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "alarm_monitor.hpp"
#include "plumb/daemon/clock.hpp"
#include "plumb/storage/reader.hpp"
#include "plumb/time.hpp"
#include "runtime_internal.hpp"

namespace plumb::daemon {
namespace runtime_detail {

storage::Event make_event(storage::EventKind kind, std::string sensor, std::string detail) {
  storage::Event e;
  e.time = now();
  e.kind = kind;
  e.sensor_id = std::move(sensor);
  e.detail = std::move(detail);
  return e;
}

std::string sensor_config_json(const config::Sensor& s) {
  nlohmann::json j;
  j["id"] = s.id;
  j["bus"] = s.bus;
  j["level"] = s.level;
  j["driver"] = s.driver.driver;
  j["address"] = s.resolved_address;
  j["x"] = fmt::format("{}dev_{}", s.x.negate ? '-' : '+', s.x.from_device_y ? 'y' : 'x');
  j["y"] = fmt::format("{}dev_{}", s.y.negate ? '-' : '+', s.y.from_device_y ? 'y' : 'x');
  j["type"] = s.type == config::SensorType::atan ? "atan" : "asin";
  j["yaw_deg"] = s.nominal_yaw_deg;
  j["poll_interval_ms"] = s.poll_interval_ms;
  if (s.bracket) {
    j["bracket_offset_x_deg"] = s.bracket->x_deg;
    j["bracket_offset_y_deg"] = s.bracket->y_deg;
    j["bracket_yaw_correction_deg"] = s.bracket->yaw_correction_deg;
  } else {
    j["bracket_offset"] = "unknown";
  }
  j["options"] = s.driver.options;
  return j.dump();
}

std::uint64_t proc_write_bytes() {
  std::ifstream f("/proc/self/io");
  std::string key;
  std::uint64_t value = 0;
  while (f >> key >> value) {
    if (key == "write_bytes:") return value;
  }
  return 0;
}

}  // namespace runtime_detail

using namespace runtime_detail;

Result<std::unique_ptr<Runtime>> Runtime::start(config::Config cfg, RuntimeOptions options) {
  std::unique_ptr<Runtime> rt(new Runtime(std::move(cfg), std::move(options)));
  rt->start_write_bytes_ = proc_write_bytes();
  rt->start_ = rt->clock_->now();  // health() measures uptime on the same clock
  if (auto s = rt->start_writer(); !s) return unexpected(std::move(s).error());
  rt->writer_->enqueue(
      make_event(storage::EventKind::daemon_start, "", fmt::format("config {}", rt->cfg_.source)));
  {
    // Under the lock: the writer's on_open hook may install calibrations at any moment, and
    // either finds the pipeline or its calibrations are the ones it is created with.
    auto calibrations = rt->current_calibrations();
    std::lock_guard lock(rt->mu_);
    if (rt->stored_calibrations_known_) calibrations = rt->stored_calibrations_;
    auto pipeline = Pipeline::create(rt->cfg_, calibrations);
    if (!pipeline) return unexpected(std::move(pipeline).error());
    rt->pipeline_.emplace(std::move(*pipeline));
  }
  // Alarms before the pollers: their stored states first, so that a restart raises nothing
  // again (docs/alarms.md "Restart").
  rt->alarms_ =
      std::make_unique<AlarmMonitor>(rt->cfg_, rt->clock_->now(), [r = rt.get()](storage::Event e) {
        (void)r->with_writer([&](storage::Writer& w) { (void)w.enqueue(std::move(e)); });
      });
  rt->alarms_->load(rt->cfg_.storage.path, rt->cfg_);
  if (auto s = rt->start_pollers(); !s) return unexpected(std::move(s).error());
  rt->record_sensor_infos();
  rt->pipeline_tick_ = rt->clock_->now();
  rt->thread_ = std::thread([r = rt.get()] { r->pipeline_loop(); });
  return rt;
}

Runtime::Runtime(config::Config cfg, RuntimeOptions options)
    : cfg_(std::move(cfg)),
      opt_(std::move(options)),
      clock_(opt_.clock != nullptr ? opt_.clock : &real_clock()) {}

Runtime::~Runtime() { stop(); }

Status Runtime::start_writer() {
  storage::WriterOptions w;
  w.db_path = cfg_.storage.path;
  w.batch_max_items = static_cast<std::size_t>(cfg_.storage.batch_max_samples);
  w.batch_max_delay = std::chrono::milliseconds(cfg_.storage.batch_max_ms > 0
                                                    ? cfg_.storage.batch_max_ms
                                                    : cfg_.storage.durability_window_s * 1000);
  w.retention.raw_keep_s = cfg_.storage.raw_retention_days * 86'400;
  w.retention.max_db_bytes = cfg_.storage.max_size_mb * 1024 * 1024;
  w.clock = clock_;
  {
    std::lock_guard lock(mu_);
    stored_calibrations_.clear();
    stored_calibrations_known_ = false;
  }
  w.on_open = [this](const std::vector<storage::Calibration>& active) {
    return on_storage_open(active);
  };
  std::error_code ec;
  const auto dir = w.db_path.parent_path();
  if (!dir.empty()) std::filesystem::create_directories(dir, ec);
  if (ec) {
    // Not fatal: the writer reports the fault and keeps samples in memory meanwhile.
    spdlog::error("storage directory {}: {}", dir.string(), ec.message());
  }
  writer_ = storage::Writer::start(std::move(w));
  // A reload that moves storage while the power is failing: the new writer commits at once.
  if (power_failing_) writer_->set_commit_at_once(true);
  // Opening happens on the writer thread; wait briefly so that calibrations can be read.
  for (int i = 0; i < 250 && writer_->stats().state == storage::WriterState::starting; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  const auto st = writer_->stats();
  if (st.state == storage::WriterState::starting) {
    spdlog::warn("storage {} is still opening; samples are buffered in memory meanwhile",
                 cfg_.storage.path);
  } else if (st.state != storage::WriterState::healthy) {
    spdlog::error(
        "storage {} not writable ({}); samples are buffered in memory and writing "
        "is retried",
        cfg_.storage.path, st.last_error);
  }
  return {};
}

Status Runtime::start_pollers(const std::vector<poller::SensorCarry>& carry) {
  // The previous pollers (reload) are gone: their lines can be released and requested again.
  if (pollers_.empty()) gpio_lines_.clear();
  const GpioLineOpener opener = opt_.open_gpio_line ? opt_.open_gpio_line : libgpiod_line_opener();
  for (const auto& bus : cfg_.buses) {
    auto w = wire_bus(cfg_, bus, opener, clock_, &output_ready_);
    if (!w) return unexpected(std::move(w).error());
    if (config::is_can_protocol(bus.protocol)) {
      // Not fatal (the poller reopens it on every poll), but said at once and clearly: this
      // is where a kernel without AF_CAN or a missing interface shows.
      if (auto o = w->poller->bus().open(); !o) {
        spdlog::error(
            "bus {}: CAN interface {} not available yet: {}; its sensors fail until it "
            "is",
            bus.name, bus.can.interface, o.error().message);
      }
    }
    if (!carry.empty()) w->poller->carry_over(carry);
    w->poller->start();
    for (auto& l : w->lines) gpio_lines_.push_back(std::move(l));
    pollers_.push_back(std::move(w->poller));
    poller_bus_.push_back(bus.name);
    spdlog::info("bus {}: {}", bus.name, w->description);
  }
  return {};
}

void Runtime::stop_pollers() {
  for (auto& p : pollers_) p->request_stop();  // all at once: each ends its transaction
  for (auto& p : pollers_) p->stop();
}

void Runtime::record_sensor_infos() {
  const auto views = sensors();
  for (const auto& s : cfg_.sensors) {
    storage::SensorInfo info;
    info.sensor_id = s.id;
    info.config_json = sensor_config_json(s);
    info.state = "configured";
    for (const auto& v : views) {
      if (v.id == s.id) info.state = v.state;
    }
    info.updated_utc_ns = utc_ns();
    writer_->enqueue(std::move(info));
  }
}

void Runtime::pipeline_loop() {
  // Event-driven: sleeps until a poller has queued a burst of readings (or stop), with no
  // timer of its own. Blocked there it is idle, not stalled (health()).
  pthread_setname_np(pthread_self(), "pipeline");
  while (!stop_.load()) {
    MonoTime until = Clock::kForever;
    if (!stall_.load()) {
      drain_once();
      const MonoTime t = clock_->now();
      // Alarms: after every burst, and at their own deadlines (a persistence completing, a
      // sensor going silent) when no reading comes; no timer when none is pending.
      if (alarms_) {
        alarms_->evaluate(t, *writer_);
        until = alarms_->deadline(t).value_or(Clock::kForever);
      }
      pipeline_tick_.store(t);
      pipeline_idle_.store(true);
    }
    clock_->wait_until(until, output_ready_);
    pipeline_idle_.store(false);
  }
}

void Runtime::drain_once() {
  std::vector<RawReading> readings;
  std::vector<poller::PollerEvent> events;
  for (auto& p : pollers_) {
    p->readings().drain(readings);
    p->events().drain(events);
  }
  std::lock_guard lock(mu_);
  if (readings.empty() && events.empty()) return;
  const MonoTime t = clock_->now();
  if (sync_checked_ == MonoTime{} || t - sync_checked_ >= Millis(opt_.clock_sync_check_ms)) {
    // adjtimex at most every clock_sync_check_ms, and only when there are readings to stamp.
    const bool was = unsynced_;
    unsynced_ =
        opt_.clock_unsynchronised ? opt_.clock_unsynchronised() : utc_clock_unsynchronised();
    sync_checked_ = t;
    // A change (or an unsynchronised clock at start) is logged and stored as an event, so that
    // status and events show it (issue 13); a synchronised start is not news.
    if (unsynced_ != was || (!sync_known_ && unsynced_)) {
      const Timestamp now = clock_->stamp();
      storage::Event se;
      se.time = now;
      se.time.utc_unsynced = unsynced_;
      se.kind = storage::EventKind::clock_sync;
      se.detail = unsynced_ ? "wall clock unsynchronised (adjtimex: STA_UNSYNC or TIME_ERROR): "
                              "UTC stamps carry quality bit 4 (16) until it is synchronised"
                            : "wall clock synchronised";
      if (unsynced_) {
        spdlog::warn("{}", se.detail);
        unsynced_since_utc_ns_ = now.utc_ns;
      } else {
        spdlog::info("{}", se.detail);
        unsynced_since_utc_ns_ = 0;
      }
      writer_->enqueue(std::move(se));
    }
    sync_known_ = true;
  }
  const bool unsynced = unsynced_;
  for (auto& r : readings) {
    if (unsynced) {
      r.quality |= kQualityClockUnsynced;
      r.time.utc_unsynced = true;
    }
    storage::Sample s = pipeline_->process(r);
    if (alarms_) alarms_->on_sample(s, mono_time(r.time.mono_ns));
    auto& v = views_[s.sensor_id];
    ++v.readings;
    v.latest = s;
    if (writer_->enqueue(std::move(s)) == 0) samples_dropped_.fetch_add(1);
  }
  for (const auto& e : events) {
    // The poller has logged the event already; here it is only stored.
    std::string detail = e.kind == poller::EventKind::state_change
                             ? fmt::format("{} -> {}: {}", poller::to_string(e.from),
                                           poller::to_string(e.to), e.reason)
                             : fmt::format("{}: {}", poller::to_string(e.kind), e.reason);
    storage::Event se;
    se.time = e.time;
    // A sensor's power switch cycling is a power_cycle event (its detail says which step);
    // the gateway's own boot is `boot` (docs/storage.md, "Event kinds").
    se.kind = e.kind == poller::EventKind::power_cycle ? storage::EventKind::power_cycle
                                                       : storage::EventKind::sensor_state;
    se.sensor_id = e.source;
    se.detail = std::move(detail);
    writer_->enqueue(std::move(se));
  }
  if (readings.empty()) return;
  std::int64_t max_interval_ms = 1000;
  for (const auto& s : cfg_.sensors)
    max_interval_ms = std::max(max_interval_ms, s.poll_interval_ms);
  const Nanos max_age = 3 * Millis(max_interval_ms);
  if (t - last_tower_ < Millis(opt_.tower_period_ms)) {
    // The alarms smooth over their own windows: they get the tower at every burst, so that a
    // sway faster than the live view's period is averaged, not aliased (docs/alarms.md).
    if (alarms_ && alarms_->wants_tower()) {
      if (auto snap = pipeline_->tower(t, max_age)) alarms_->on_tower(*snap, t);
    }
  } else {
    if (auto snap = pipeline_->tower(t, max_age)) {
      if (last_tower_store_ == MonoTime{} ||
          t - last_tower_store_ >= Millis(opt_.tower_store_period_ms)) {
        for (auto& row : pipeline_->tower_rows(*snap)) writer_->enqueue(std::move(row));
        last_tower_store_ = t;
      }
      if (alarms_) alarms_->on_tower(*snap, t);
      tower_ = std::move(snap);
      last_tower_ = t;
    }
  }
}

void Runtime::stop() {
  if (!writer_) return;
  stop_.store(true);
  output_ready_.notify();
  if (thread_.joinable()) thread_.join();
  stop_pollers();
  drain_once();
  pollers_.clear();
  writer_->enqueue(make_event(storage::EventKind::daemon_stop, "", "orderly stop"));
  std::lock_guard writer_lock(writer_mu_);
  writer_->stop();
  const auto st = writer_->stats();
  spdlog::info("stopped: {} samples accepted, {} committed, {} buffered", st.accepted, st.committed,
               st.buffered);
  writer_.reset();
}

void Runtime::power_fail(bool asserted, const std::string& detail) {
  std::lock_guard writer_lock(writer_mu_);
  power_failing_ = asserted;
  if (!writer_) return;
  // The event first: it commits with everything queued before it (events are immediate), and
  // commit-at-once then covers everything after it.
  writer_->enqueue(make_event(
      asserted ? storage::EventKind::power_fail : storage::EventKind::power_restored, "", detail));
  writer_->set_commit_at_once(asserted);
  writer_->flush();
}

bool Runtime::with_writer(const std::function<void(storage::Writer&)>& fn) {
  std::lock_guard lock(writer_mu_);
  if (!writer_) return false;
  fn(*writer_);
  return true;
}

}  // namespace plumb::daemon
