// SPDX-License-Identifier: Apache-2.0
// plumbd's runtime: pollers, pipeline thread, storage writer, health, reload (runtime.hpp).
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

namespace plumb::daemon {
namespace {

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

}  // namespace

std::string Health::summary() const {
  std::string s = fmt::format("{} sensors: {} ok, {} degraded, {} faulted; {} samples stored",
                              sensors, ok, degraded, faulted, samples_committed);
  if (samples_dropped > 0) s += fmt::format(", {} dropped", samples_dropped);
  s += fmt::format("; storage {}", storage_state);
  if (!storage_error.empty()) s += fmt::format(" ({})", storage_error);
  if (!uncalibrated_after_recovery.empty()) {
    s += fmt::format("; {} sensors UNCALIBRATED AFTER RECOVERY of a corrupt database ({})",
                     uncalibrated_after_recovery.size(),
                     fmt::join(uncalibrated_after_recovery, ", "));
  }
  if (!scheduler_alive) s += "; SCHEDULER STALLED";
  if (!writer_alive) s += "; WRITER STALLED";
  if (clock_unsynchronised) s += "; clock unsynchronised";
  return s;
}

namespace {
// write_bytes of /proc/self/io (proc(5)): bytes this process caused to be sent to the
// storage layer (page-cache pages it dirtied), all threads; 0 when unreadable.
std::uint64_t proc_write_bytes() {
  std::ifstream f("/proc/self/io");
  std::string key;
  std::uint64_t value = 0;
  while (f >> key >> value) {
    if (key == "write_bytes:") return value;
  }
  return 0;
}
}  // namespace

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
  rt->alarms_ = std::make_unique<AlarmMonitor>(
      rt->cfg_, to_mono_ns(rt->clock_->now()), [r = rt.get()](storage::Event e) {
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

std::function<void(storage::Sample&)> Runtime::on_storage_open(
    const std::vector<storage::Calibration>& active) {
  std::map<std::string, ActiveCalibration> cals;
  for (const auto& c : active) {
    if (auto a = from_stored(c)) {
      cals.emplace(c.sensor_id, *a);
    } else {
      spdlog::error("sensor {}: {}; the sensor runs uncalibrated", c.sensor_id, a.error().message);
    }
  }
  std::lock_guard lock(mu_);
  stored_calibrations_ = cals;
  stored_calibrations_known_ = true;
  if (!pipeline_) {  // start() creates the pipeline with these
    for (const auto& [id, a] : cals) spdlog::info("sensor {}: calibration {}", id, a.id);
    return {};
  }
  for (const auto& id : pipeline_->sensor_ids()) {  // not cfg_: reload replaces it unlocked
    const auto it = cals.find(id);
    const ActiveCalibration want = it != cals.end() ? it->second : ActiveCalibration{};
    const std::int64_t before = pipeline_->calibration_id(id);
    if (before == want.id) continue;
    if (auto st = pipeline_->set_calibration(id, want); !st) {
      spdlog::error("sensor {}: calibration {} from storage rejected: {}", id, want.id,
                    st.error().message);
      continue;
    }
    spdlog::warn("sensor {}: calibration {} from storage, now that it is open (pipeline had {})",
                 id, want.id, before);
  }
  // Samples processed before this point may lack the calibration they should have had.
  return [this](storage::Sample& sample) {
    std::lock_guard l(mu_);
    if (pipeline_) (void)pipeline_->recorrect(sample);
  };
}

std::map<std::string, ActiveCalibration> Runtime::current_calibrations() {
  {
    std::lock_guard lock(mu_);
    if (stored_calibrations_known_) return stored_calibrations_;
  }
  auto loaded = load_calibrations();
  return loaded ? *loaded : std::map<std::string, ActiveCalibration>{};
}

std::optional<std::map<std::string, ActiveCalibration>> Runtime::load_calibrations() {
  std::map<std::string, ActiveCalibration> out;
  auto reader = storage::Reader::open(cfg_.storage.path);
  if (!reader) {
    spdlog::warn(
        "cannot read calibrations from {} ({}): sensors start uncalibrated and get "
        "their calibrations when storage opens",
        cfg_.storage.path, reader.error().message);
    return std::nullopt;
  }
  for (const auto& s : cfg_.sensors) {
    auto id = reader->active_calibration(s.id);
    if (!id) {
      spdlog::warn(
          "cannot read calibrations from {} ({}): sensors start uncalibrated and get "
          "their calibrations when storage opens",
          cfg_.storage.path, id.error().message);
      return std::nullopt;
    }
    if (*id == 0) continue;
    auto all = reader->calibrations(s.id);
    if (!all) continue;
    const auto it = std::find_if(all->begin(), all->end(),
                                 [&](const storage::Calibration& c) { return c.id == *id; });
    if (it == all->end()) continue;
    if (auto a = from_stored(*it)) {
      out.emplace(s.id, *a);
      spdlog::info("sensor {}: calibration {} ({})", s.id, it->id, it->model);
    } else {
      spdlog::error("sensor {}: {}; the sensor runs uncalibrated", s.id, a.error().message);
    }
  }
  return out;
}

// A sensor keeps its schedule across a reload when nothing it is polled with changed: its own
// section (sensor_config_json: driver, address, interval, options, ...) and its bus's
// protocol, port, baud rate, CAN interface and transaction deadline.
std::string schedule_fingerprint(const config::Config& cfg, const config::Sensor& s) {
  std::string f = sensor_config_json(s);
  for (const auto& b : cfg.buses) {
    if (b.name != s.bus) continue;
    f += fmt::format("|{}|{}|{}|{}|{}", b.protocol, b.options.serial.device, b.options.serial.baud,
                     b.can.interface, transaction_deadline_ms(cfg, b));
  }
  return f;
}

std::vector<poller::SensorCarry> Runtime::carry_for(const config::Config& next) const {
  std::vector<poller::SensorCarry> out;
  for (const auto& p : pollers_) {
    for (const auto& st : p->status()) {
      const auto old_it = std::find_if(cfg_.sensors.begin(), cfg_.sensors.end(),
                                       [&](const config::Sensor& c) { return c.id == st.id; });
      const auto new_it = std::find_if(next.sensors.begin(), next.sensors.end(),
                                       [&](const config::Sensor& c) { return c.id == st.id; });
      if (new_it == next.sensors.end()) continue;
      const bool same = old_it != cfg_.sensors.end() &&
                        schedule_fingerprint(cfg_, *old_it) == schedule_fingerprint(next, *new_it);
      out.push_back({st, same});
    }
  }
  return out;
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
        alarms_->evaluate(to_mono_ns(t), *writer_);
        const auto deadline_ns = alarms_->deadline_mono_ns(to_mono_ns(t));
        until = deadline_ns ? mono_time(*deadline_ns) : Clock::kForever;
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
  const std::int64_t t_ns = to_mono_ns(t);  // the alarms' and the tower's time (samples' mono_ns)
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
    if (alarms_) alarms_->on_sample(s, r.time.mono_ns);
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
  const std::int64_t max_age_ns = Nanos(3 * Millis(max_interval_ms)).count();
  if (t - last_tower_ < Millis(opt_.tower_period_ms)) {
    // The alarms smooth over their own windows: they get the tower at every burst, so that a
    // sway faster than the live view's period is averaged, not aliased (docs/alarms.md).
    if (alarms_ && alarms_->wants_tower()) {
      if (auto snap = pipeline_->tower(t_ns, max_age_ns)) alarms_->on_tower(*snap, t_ns);
    }
  } else {
    if (auto snap = pipeline_->tower(t_ns, max_age_ns)) {
      if (last_tower_store_ == MonoTime{} ||
          t - last_tower_store_ >= Millis(opt_.tower_store_period_ms)) {
        for (auto& row : pipeline_->tower_rows(*snap)) writer_->enqueue(std::move(row));
        last_tower_store_ = t;
      }
      if (alarms_) alarms_->on_tower(*snap, t_ns);
      tower_ = std::move(snap);
      last_tower_ = t;
    }
  }
}

Status Runtime::reload(config::Config cfg) {
  spdlog::info("reloading configuration from {}", cfg.source);
  stop_.store(true);
  output_ready_.notify();
  if (thread_.joinable()) thread_.join();
  stop_pollers();
  drain_once();  // readings queued by the old pollers go to storage, not away
  // Each sensor's counters, and its schedule unless its settings change, go to the new
  // pollers: a reload (or a storm of them) never makes every sensor due at once.
  const auto carry = carry_for(cfg);
  pollers_.clear();
  poller_bus_.clear();
  Status result;
  const std::string old_storage = cfg_.storage.path;
  const bool new_storage = cfg.storage.path != old_storage;
  cfg_ = std::move(cfg);
  if (new_storage) {
    // A changed storage.path is applied: everything queued is committed to the old database
    // first (the writer's last commit), then the new one is opened; its calibrations apply.
    writer_->enqueue(make_event(storage::EventKind::storage_note, "",
                                fmt::format("storage moves to {} (reload)", cfg_.storage.path)));
    std::lock_guard writer_lock(writer_mu_);
    writer_->stop();
    const auto st = writer_->stats();
    spdlog::warn("storage: moving from {} to {}: {} samples committed to the old database{}",
                 old_storage, cfg_.storage.path, st.committed,
                 st.accepted > st.committed
                     ? fmt::format(", {} could not be written there", st.accepted - st.committed)
                     : std::string());
    if (auto s = start_writer(); !s) return s;
    writer_->enqueue(make_event(storage::EventKind::storage_note, "",
                                fmt::format("storage moved here from {} (reload)", old_storage)));
  }
  {
    auto calibrations = current_calibrations();
    std::lock_guard lock(mu_);
    if (stored_calibrations_known_) calibrations = stored_calibrations_;
    if (new_storage && pipeline_) {
      for (const auto& s : cfg_.sensors) {
        const std::int64_t before = pipeline_->calibration_id(s.id);
        if (before != 0 && calibrations.count(s.id) == 0) {
          spdlog::warn(
              "sensor {}: calibration {} is in the old database {}, not in {}; the "
              "sensor now runs uncalibrated (plumbctl calib apply)",
              s.id, before, old_storage, cfg_.storage.path);
        }
      }
    }
    auto pipeline = Pipeline::create(cfg_, calibrations);
    if (pipeline) {
      pipeline_.emplace(std::move(*pipeline));
      // A sensor's latest sample stays (its counters are the pollers', carried over); one no
      // longer configured goes.
      std::erase_if(views_, [&](const auto& v) {
        return std::none_of(cfg_.sensors.begin(), cfg_.sensors.end(),
                            [&](const config::Sensor& c) { return c.id == v.first; });
      });
      tower_.reset();
    } else {
      // Validation makes this unlikely, but never leave the daemon without its pipeline
      // thread (the watchdog would stop and systemd restart it into the same state): keep
      // the previous pipeline and go on polling.
      spdlog::error("reload: {}; the previous pipeline stays in use", pipeline.error().message);
      result = fail(pipeline.error().code, pipeline.error().message);
    }
  }
  writer_->enqueue(
      make_event(storage::EventKind::reload, "", fmt::format("config {}", cfg_.source)));
  if (alarms_) alarms_->reconfigure(cfg_, to_mono_ns(clock_->now()));
  auto started = start_pollers(carry);
  record_sensor_infos();
  stop_.store(false);
  pipeline_tick_ = clock_->now();
  thread_ = std::thread([this] { pipeline_loop(); });
  if (!result) return result;
  return started;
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

std::vector<SensorView> Runtime::sensors() const {
  std::vector<SensorView> out;
  const auto recovery = writer_ ? writer_->recovery() : storage::RecoveryReport{};
  // After a corrupt database was replaced: a sensor without a calibration now whose
  // calibration could not come back (no usable export, or its entries failed).
  const auto lost = [&](const SensorView& v) {
    if (recovery.moved_aside.empty() || v.calibration_id != 0) return false;
    return recovery.restored_from.empty() ||
           std::find(recovery.unrestored_sensors.begin(), recovery.unrestored_sensors.end(),
                     v.id) != recovery.unrestored_sensors.end();
  };
  std::lock_guard lock(mu_);
  for (std::size_t i = 0; i < pollers_.size(); ++i) {
    for (const auto& st : pollers_[i]->status()) {
      SensorView v;
      v.id = st.id;
      v.bus = poller_bus_[i];
      v.state = poller::to_string(st.state);
      v.last_error = st.last_error;
      v.readings = st.readings;
      v.failures = st.failures;
      if (auto it = views_.find(st.id); it != views_.end()) v.latest = it->second.latest;
      if (pipeline_) v.calibration_id = pipeline_->calibration_id(st.id);
      for (const auto& c : cfg_.sensors) {
        if (c.id == st.id) v.level = c.level;
      }
      v.uncalibrated_after_recovery = lost(v);
      out.push_back(std::move(v));
    }
  }
  for (const auto& c : cfg_.sensors) {  // sensors of a bus that failed to start (reload)
    if (std::none_of(out.begin(), out.end(), [&](const SensorView& v) { return v.id == c.id; })) {
      SensorView v{c.id, c.bus, c.level, "unsupported", "bus not polled", 0, std::nullopt, 0, 0};
      if (pipeline_) v.calibration_id = pipeline_->calibration_id(c.id);
      v.uncalibrated_after_recovery = lost(v);
      out.push_back(std::move(v));
    }
  }
  return out;
}

Status Runtime::set_calibration(const std::string& sensor_id,
                                const ActiveCalibration& calibration) {
  std::lock_guard lock(mu_);
  if (!pipeline_) return fail(Errc::internal, "no pipeline");
  auto st = pipeline_->set_calibration(sensor_id, calibration);
  if (st && stored_calibrations_known_) {
    if (calibration.id == 0)
      stored_calibrations_.erase(sensor_id);
    else
      stored_calibrations_[sensor_id] = calibration;
  }
  return st;
}

std::optional<TowerSnapshot> Runtime::tower() const {
  std::lock_guard lock(mu_);
  return tower_;
}

Health Runtime::health() const {
  Health h;
  const MonoTime t = clock_->now();
  const Nanos limit = Millis(opt_.stall_limit_ms);
  for (const auto& v : sensors()) {
    if (v.uncalibrated_after_recovery) h.uncalibrated_after_recovery.push_back(v.id);
    ++h.sensors;
    if (v.state == "ok")
      ++h.ok;
    else if (v.state == "degraded")
      ++h.degraded;
    else
      ++h.faulted;
  }
  h.scheduler_alive = pipeline_idle_.load() || t - pipeline_tick_.load() < limit;
  {
    std::lock_guard lock(mu_);
    h.clock_unsynchronised = unsynced_;
    h.clock_unsynchronised_since_utc_ns = unsynced_since_utc_ns_;
  }
  {
    std::lock_guard lock(mu_);
    for (const auto& p : pollers_) {
      for (const auto& st : p->status()) {
        // A sensor long past its due time means the bus thread is not scheduling.
        if (st.next_due != MonoTime{} && t - st.next_due > limit) h.scheduler_alive = false;
      }
    }
  }
  if (writer_) {
    const auto st = writer_->stats();
    h.samples_accepted = st.accepted;
    h.samples_committed = st.committed;
    h.samples_dropped = st.overflowed + samples_dropped_.load();
    switch (st.state) {
      case storage::WriterState::starting:
        h.storage_state = "starting";
        break;
      case storage::WriterState::healthy:
        h.storage_state = "healthy";
        break;
      case storage::WriterState::faulted:
        h.storage_state = "faulted";
        break;
      case storage::WriterState::stopped:
        h.storage_state = "stopped";
        break;
    }
    if (st.state == storage::WriterState::faulted) h.storage_error = st.last_error;
    h.writer_alive = st.state != storage::WriterState::stopped;
    if (auto rec = writer_->recovery(); !rec.moved_aside.empty()) h.recovery = std::move(rec);
  }
  const std::uint64_t wb = proc_write_bytes();
  h.write_bytes = wb >= start_write_bytes_ ? wb - start_write_bytes_ : 0;
  const double up_s = static_cast<double>((t - start_).count()) * 1e-9;
  if (up_s >= 1.0) h.write_bytes_per_day = static_cast<double>(h.write_bytes) * 86400.0 / up_s;
  if (cfg_.storage.card_endurance_tbw > 0 && h.write_bytes_per_day > 0) {
    h.card_life_years = cfg_.storage.card_endurance_tbw * 1e12 / (h.write_bytes_per_day * 365.25);
  }
  return h;
}

}  // namespace plumb::daemon
