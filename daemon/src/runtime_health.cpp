// SPDX-License-Identifier: Apache-2.0
// The runtime's views: per-sensor state, the tower snapshot and the health summary that
// status and the watchdog use (runtime.hpp).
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
