// plumbd's runtime: pollers, pipeline thread, storage writer, health, reload (runtime.hpp).
#include "plumb/daemon/runtime.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "plumb/daemon/clock.hpp"
#include "plumb/storage/reader.hpp"
#include "plumb/time.hpp"

namespace plumb::daemon {
namespace {

constexpr std::int64_t kNsPerMs = 1'000'000;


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
  if (!scheduler_alive) s += "; SCHEDULER STALLED";
  if (!writer_alive) s += "; WRITER STALLED";
  return s;
}

Result<std::unique_ptr<Runtime>> Runtime::start(config::Config cfg, RuntimeOptions options) {
  std::unique_ptr<Runtime> rt(new Runtime(std::move(cfg), options));
  if (auto s = rt->start_writer(); !s) return unexpected(std::move(s).error());
  rt->writer_->enqueue(make_event(storage::EventKind::daemon_start, "",
                                  fmt::format("config {}", rt->cfg_.source)));
  auto pipeline = Pipeline::create(rt->cfg_, rt->load_calibrations());
  if (!pipeline) return unexpected(std::move(pipeline).error());
  rt->pipeline_.emplace(std::move(*pipeline));
  if (auto s = rt->start_pollers(); !s) return unexpected(std::move(s).error());
  rt->record_sensor_infos();
  rt->pipeline_tick_mono_ns_ = monotonic_ns();
  rt->thread_ = std::thread([r = rt.get()] { r->pipeline_loop(); });
  return rt;
}

Runtime::~Runtime() { stop(); }

Status Runtime::start_writer() {
  storage::WriterOptions w;
  w.db_path = cfg_.storage.path;
  w.batch_max_items = static_cast<std::size_t>(cfg_.storage.batch_max_samples);
  w.batch_max_delay = std::chrono::milliseconds(cfg_.storage.batch_max_ms);
  w.retention.raw_keep_s = cfg_.storage.raw_retention_days * 86'400;
  w.retention.max_db_bytes = cfg_.storage.max_size_mb * 1024 * 1024;
  std::error_code ec;
  const auto dir = w.db_path.parent_path();
  if (!dir.empty()) std::filesystem::create_directories(dir, ec);
  if (ec) {
    // Not fatal: the writer reports the fault and keeps samples in memory meanwhile.
    spdlog::error("storage directory {}: {}", dir.string(), ec.message());
  }
  writer_ = storage::Writer::start(std::move(w));
  // Opening happens on the writer thread; wait briefly so that calibrations can be read.
  for (int i = 0; i < 250 && writer_->stats().state == storage::WriterState::starting; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  const auto st = writer_->stats();
  if (st.state == storage::WriterState::starting) {
    spdlog::warn("storage {} is still opening; samples are buffered in memory meanwhile",
                 cfg_.storage.path);
  } else if (st.state != storage::WriterState::healthy) {
    spdlog::error("storage {} not writable ({}); samples are buffered in memory and writing "
                  "is retried",
                  cfg_.storage.path, st.last_error);
  }
  return {};
}

std::map<std::string, ActiveCalibration> Runtime::load_calibrations() {
  std::map<std::string, ActiveCalibration> out;
  auto reader = storage::Reader::open(cfg_.storage.path);
  if (!reader) {
    spdlog::warn("cannot read calibrations from {} ({}): sensors start uncalibrated",
                 cfg_.storage.path, reader.error().message);
    return out;
  }
  for (const auto& s : cfg_.sensors) {
    auto id = reader->active_calibration(s.id);
    if (!id || *id == 0) continue;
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

Status Runtime::start_pollers() {
  // The previous pollers (reload) are gone: their lines can be released and requested again.
  if (pollers_.empty()) gpio_lines_.clear();
  const GpioLineOpener opener =
      opt_.open_gpio_line ? opt_.open_gpio_line : libgpiod_line_opener();
  for (const auto& bus : cfg_.buses) {
    auto w = wire_bus(cfg_, bus, opener);
    if (!w) return unexpected(std::move(w).error());
    if (config::is_can_protocol(bus.protocol)) {
      // Not fatal (the poller reopens it on every poll), but said at once and clearly: this
      // is where a kernel without AF_CAN or a missing interface shows.
      if (auto o = w->poller->bus().open(); !o) {
        spdlog::error("bus {}: CAN interface {} not available yet: {}; its sensors fail until it "
                      "is",
                      bus.name, bus.can.interface, o.error().message);
      }
    }
    w->poller->start();
    for (auto& l : w->lines) gpio_lines_.push_back(std::move(l));
    pollers_.push_back(std::move(w->poller));
    poller_bus_.push_back(bus.name);
    spdlog::info("bus {}: {}", bus.name, w->description);
  }
  return {};
}

void Runtime::stop_pollers() {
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
  while (!stop_.load()) {
    if (!stall_.load()) {
      drain_once();
      pipeline_tick_mono_ns_.store(monotonic_ns());
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(opt_.pipeline_period_ms));
  }
}

void Runtime::drain_once() {
  std::vector<RawReading> readings;
  std::vector<poller::PollerEvent> events;
  for (auto& p : pollers_) {
    p->readings().drain(readings);
    p->events().drain(events);
  }
  const bool unsynced = utc_clock_unsynchronised();
  std::lock_guard lock(mu_);
  for (auto& r : readings) {
    if (unsynced) {
      r.quality |= kQualityClockUnsynced;
      r.time.utc_unsynced = true;
    }
    storage::Sample s = pipeline_->process(r);
    auto& v = views_[s.sensor_id];
    ++v.readings;
    v.latest = s;
    if (writer_->enqueue(std::move(s)) == 0) samples_dropped_.fetch_add(1);
  }
  for (const auto& e : events) {
    // The poller has logged the event already; here it is only stored.
    std::string detail =
        e.kind == poller::EventKind::state_change
            ? fmt::format("{} -> {}: {}", poller::to_string(e.from), poller::to_string(e.to),
                          e.reason)
            : fmt::format("{}: {}", poller::to_string(e.kind), e.reason);
    storage::Event se;
    se.time = e.time;
    // storage's power_cycle is the gateway's own (a new boot id); a sensor's power switch
    // cycling is a sensor event, its detail says which.
    se.kind = storage::EventKind::sensor_state;
    se.sensor_id = e.source;
    se.detail = std::move(detail);
    writer_->enqueue(std::move(se));
  }
  const std::int64_t t = monotonic_ns();
  if (t - last_tower_mono_ns_ >= opt_.tower_period_ms * kNsPerMs) {
    std::int64_t max_interval_ms = 1000;
    for (const auto& s : cfg_.sensors) max_interval_ms = std::max(max_interval_ms, s.poll_interval_ms);
    if (auto snap = pipeline_->tower(t, 3 * max_interval_ms * kNsPerMs)) {
      for (auto& row : pipeline_->tower_rows(*snap)) writer_->enqueue(std::move(row));
      tower_ = std::move(snap);
      last_tower_mono_ns_ = t;
    }
  }
}

Status Runtime::reload(config::Config cfg) {
  spdlog::info("reloading configuration from {}", cfg.source);
  stop_.store(true);
  if (thread_.joinable()) thread_.join();
  stop_pollers();
  drain_once();  // readings queued by the old pollers go to storage, not away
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
    auto calibrations = load_calibrations();
    if (new_storage && pipeline_) {
      for (const auto& s : cfg_.sensors) {
        const std::int64_t before = pipeline_->calibration_id(s.id);
        if (before != 0 && calibrations.count(s.id) == 0) {
          spdlog::warn("sensor {}: calibration {} is in the old database {}, not in {}; the "
                       "sensor now runs uncalibrated (plumbctl calib apply)",
                       s.id, before, old_storage, cfg_.storage.path);
        }
      }
    }
    auto pipeline = Pipeline::create(cfg_, calibrations);
    if (pipeline) {
      std::lock_guard lock(mu_);
      pipeline_.emplace(std::move(*pipeline));
      views_.clear();
      tower_.reset();
    } else {
      // Validation makes this unlikely, but never leave the daemon without its pipeline
      // thread (the watchdog would stop and systemd restart it into the same state): keep
      // the previous pipeline and go on polling.
      spdlog::error("reload: {}; the previous pipeline stays in use",
                    pipeline.error().message);
      result = fail(pipeline.error().code, pipeline.error().message);
    }
  }
  writer_->enqueue(make_event(storage::EventKind::reload, "", fmt::format("config {}", cfg_.source)));
  auto started = start_pollers();
  record_sensor_infos();
  stop_.store(false);
  pipeline_tick_mono_ns_ = monotonic_ns();
  thread_ = std::thread([this] { pipeline_loop(); });
  if (!result) return result;
  return started;
}

void Runtime::stop() {
  if (!writer_) return;
  stop_.store(true);
  if (thread_.joinable()) thread_.join();
  stop_pollers();
  drain_once();
  pollers_.clear();
  writer_->enqueue(make_event(storage::EventKind::daemon_stop, "", "orderly stop"));
  std::lock_guard writer_lock(writer_mu_);
  writer_->stop();
  const auto st = writer_->stats();
  spdlog::info("stopped: {} samples accepted, {} committed, {} buffered", st.accepted,
               st.committed, st.buffered);
  writer_.reset();
}

bool Runtime::with_writer(const std::function<void(storage::Writer&)>& fn) {
  std::lock_guard lock(writer_mu_);
  if (!writer_) return false;
  fn(*writer_);
  return true;
}

std::vector<SensorView> Runtime::sensors() const {
  std::vector<SensorView> out;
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
      out.push_back(std::move(v));
    }
  }
  for (const auto& c : cfg_.sensors) {  // sensors of a bus that failed to start (reload)
    if (std::none_of(out.begin(), out.end(), [&](const SensorView& v) { return v.id == c.id; })) {
      out.push_back(SensorView{c.id, c.bus, c.level, "unsupported", "bus not polled", 0,
                               std::nullopt, 0, 0});
    }
  }
  return out;
}

Status Runtime::set_calibration(const std::string& sensor_id,
                                const ActiveCalibration& calibration) {
  std::lock_guard lock(mu_);
  if (!pipeline_) return fail(Errc::internal, "no pipeline");
  return pipeline_->set_calibration(sensor_id, calibration);
}

std::optional<TowerSnapshot> Runtime::tower() const {
  std::lock_guard lock(mu_);
  return tower_;
}

Health Runtime::health() const {
  Health h;
  const std::int64_t t = monotonic_ns();
  const std::int64_t limit = opt_.stall_limit_ms * kNsPerMs;
  for (const auto& v : sensors()) {
    ++h.sensors;
    if (v.state == "ok") ++h.ok;
    else if (v.state == "degraded") ++h.degraded;
    else ++h.faulted;
  }
  h.scheduler_alive = t - pipeline_tick_mono_ns_.load() < limit;
  {
    std::lock_guard lock(mu_);
    for (const auto& p : pollers_) {
      for (const auto& st : p->status()) {
        // A sensor long past its due time means the bus thread is not scheduling.
        if (st.next_due_mono_ns != 0 && t - st.next_due_mono_ns > limit) h.scheduler_alive = false;
      }
    }
  }
  if (writer_) {
    const auto st = writer_->stats();
    h.samples_accepted = st.accepted;
    h.samples_committed = st.committed;
    h.samples_dropped = st.overflowed + samples_dropped_.load();
    switch (st.state) {
      case storage::WriterState::starting: h.storage_state = "starting"; break;
      case storage::WriterState::healthy: h.storage_state = "healthy"; break;
      case storage::WriterState::faulted: h.storage_state = "faulted"; break;
      case storage::WriterState::stopped: h.storage_state = "stopped"; break;
    }
    if (st.state == storage::WriterState::faulted) h.storage_error = st.last_error;
    h.writer_alive = st.state != storage::WriterState::stopped;
  }
  return h;
}

}  // namespace plumb::daemon
