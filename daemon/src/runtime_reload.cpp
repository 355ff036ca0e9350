// SPDX-License-Identifier: Apache-2.0
// Runtime::reload: a new configuration replaces the pollers and the pipeline's sensors;
// a sensor whose polling did not change keeps its schedule (runtime.hpp).
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>

#include "alarm_monitor.hpp"
#include "plumb/daemon/clock.hpp"
#include "plumb/daemon/runtime.hpp"
#include "plumb/storage/reader.hpp"
#include "plumb/time.hpp"
#include "runtime_internal.hpp"

namespace plumb::daemon {

using namespace runtime_detail;

namespace {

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

}  // namespace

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
  if (alarms_) alarms_->reconfigure(cfg_, clock_->now());
  auto started = start_pollers(carry);
  record_sensor_infos();
  stop_.store(false);
  pipeline_tick_ = clock_->now();
  thread_ = std::thread([this] { pipeline_loop(); });
  if (!result) return result;
  return started;
}

}  // namespace plumb::daemon
