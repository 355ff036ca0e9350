// SPDX-License-Identifier: Apache-2.0
// The runtime's active calibrations: read before storage opens, taken from the writer
// when it does, and changed by calib.apply or rollback (runtime.hpp).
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

}  // namespace plumb::daemon
