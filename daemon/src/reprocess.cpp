// SPDX-License-Identifier: Apache-2.0
// Background re-correction of stored samples under a new calibration (reprocess.hpp).
#include "reprocess.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <future>
#include <optional>

#include "plumb/daemon/pipeline.hpp"
#include "plumb/daemon/runtime.hpp"
#include "plumb/storage/reader.hpp"
#include "plumb/time.hpp"
#include "writer_wait.hpp"

namespace plumb::daemon {

Reprocessor::Reprocessor(Runtime& runtime, config::Config config, ReprocessOptions options)
    : runtime_(runtime), config_(std::move(config)), options_(options) {
  thread_ = std::thread([this] { run(); });
}

Reprocessor::~Reprocessor() {
  stop_.store(true);
  {
    std::lock_guard lk(mu_);
    woken_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void Reprocessor::wake() {
  {
    std::lock_guard lk(mu_);
    woken_ = true;
  }
  cv_.notify_all();
}

namespace {

// The corrections of one chunk under the job's calibration, with the pipeline's rules
// (pipeline.cpp Pipeline::process): bad quality keeps no corrected values, a reading the
// model cannot correct neither.
Result<std::vector<storage::Recorrection>> correct_chunk(
    const config::Config& cfg, const storage::ReprocessJob& job, const storage::Calibration& stored,
    const std::vector<storage::StoredSample>& rows) {
  const config::Sensor* sensor = nullptr;
  for (const auto& s : cfg.sensors) {
    if (s.id == job.sensor_id) sensor = &s;
  }
  if (sensor == nullptr)
    return fail(Errc::not_found, "sensor " + job.sensor_id + " is not configured");
  auto active = from_stored(stored);
  if (!active) return unexpected(std::move(active).error());
  auto plan = model::ApplyPlan::make(sensor_setup(cfg, *sensor, *active));
  if (!plan) return unexpected(std::move(plan).error());
  std::vector<storage::Recorrection> out;
  out.reserve(rows.size());
  for (const auto& row : rows) {
    const auto& s = row.sample;
    storage::Recorrection r;
    r.utc_ns = s.time.utc_ns;
    if ((s.quality & kQualityBadMask) == 0) {
      // As the pipeline corrects a fresh sample: temperature compensation first
      // (docs/conventions.md §6).
      const auto t = plan->apply(s.x_deg, s.y_deg, s.temperature_c);
      if (t.status == model::ApplyStatus::ok) {
        r.corrected = storage::CorrectedTilt{t.xt_deg, t.yt_deg, t.tilt_deg, t.lean_azimuth_deg,
                                             job.calibration_id};
      }
    }
    out.push_back(r);
  }
  return out;
}

}  // namespace

void Reprocessor::run() {
  std::optional<storage::Reader> rd;
  auto idle = [&](std::int64_t ms) {
    std::unique_lock lk(mu_);
    cv_.wait_for(lk, std::chrono::milliseconds(ms), [&] { return woken_ || stop_.load(); });
    woken_ = false;
  };
  // With no job running the thread sleeps until calib.apply queues one (wake()): no periodic
  // look at the table, which would wake the gateway once a second for nothing (issue 12),
  // and no reader kept open between jobs. A reader held open while the database's -shm is
  // read-only keeps SQLite's wal-index of the file read-only for every connection of the
  // process, so the writer could not resume after the file's mode is fixed (issue 17 item
  // 4; StorageRecoveryDaemon.ReadOnlyDatabaseFixedByChmodIsCommittedWithoutARestart).
  auto idle_until_woken = [&] {
    rd.reset();
    std::unique_lock lk(mu_);
    cv_.wait(lk, [&] { return woken_ || stop_.load(); });
    woken_ = false;
  };
  while (!stop_.load()) {
    if (!rd) {
      auto r = storage::Reader::open(config_.storage.path);
      if (!r) {
        idle(options_.idle_poll_ms);
        continue;
      }
      rd.emplace(std::move(*r));
    }
    auto jobs = rd->reprocess_jobs("");
    if (!jobs) {  // e.g. the table does not exist yet (writer still opening)
      rd.reset();
      idle(options_.idle_poll_ms);
      continue;
    }
    std::optional<storage::ReprocessJob> job;
    for (auto& j : *jobs) {
      if (j.state == "running") {
        job = std::move(j);
        break;
      }
    }
    if (!job) {
      idle_until_woken();
      continue;
    }
    auto finish = [&](const std::string& state, const std::string& error) {
      job->state = state;
      job->error = error;
      job->updated_utc_ns = utc_ns();
      std::future<storage::SqlStatus> f;
      runtime_.with_writer([&](storage::Writer& w) {
        f = w.reprocess_chunk(*job, {});
        storage::Event e;
        e.time = plumb::now();
        e.kind = storage::EventKind::calibration_change;
        e.sensor_id = job->sensor_id;
        e.detail =
            state == "done"
                ? fmt::format("reprocess job {} done: {} samples re-corrected with calibration {}",
                              job->id, job->done_rows, job->calibration_id)
                : fmt::format("reprocess job {} failed: {}", job->id, error);
        w.enqueue(std::move(e));
      });
      (void)wait_writer_until(f, std::nullopt, stop_);
      if (state == "done") {
        spdlog::info("reprocess job {} of sensor {} done: {} samples", job->id, job->sensor_id,
                     job->done_rows);
      } else {
        spdlog::error("reprocess job {} of sensor {} failed: {}", job->id, job->sensor_id, error);
      }
    };
    auto cals = rd->calibrations(job->sensor_id);
    if (!cals) {
      finish("failed", cals.error().message);
      continue;
    }
    const storage::Calibration* cal = nullptr;
    for (const auto& c : *cals) {
      if (c.id == job->calibration_id) cal = &c;
    }
    if (cal == nullptr) {
      finish("failed", fmt::format("calibration {} not found", job->calibration_id));
      continue;
    }
    auto rows =
        rd->samples(job->sensor_id, job->next_utc_ns, job->to_utc_ns, options_.chunk_samples);
    if (!rows) {
      finish("failed", rows.error().message);
      continue;
    }
    if (rows->empty()) {
      job->next_utc_ns = job->to_utc_ns;
      finish("done", "");
      continue;
    }
    auto updates = correct_chunk(config_, *job, *cal, *rows);
    if (!updates) {
      finish("failed", updates.error().message);
      continue;
    }
    job->done_rows += static_cast<std::int64_t>(rows->size());
    // The total was counted from the committed samples when the job was made; a sample
    // stamped before the apply but still on its way through the pipeline then is committed
    // later and re-corrected too, so the total follows what was really done.
    job->total_rows = std::max(job->total_rows, job->done_rows);
    job->next_utc_ns = rows->back().sample.time.utc_ns + 1;
    job->updated_utc_ns = utc_ns();
    std::future<storage::SqlStatus> f;
    if (!runtime_.with_writer(
            [&](storage::Writer& w) { f = w.reprocess_chunk(*job, std::move(*updates)); }))
      return;
    if (!wait_writer_until(f, std::nullopt, stop_)) return;  // stopping: resumes at next start
    if (auto st = f.get(); !st) {
      spdlog::warn("reprocess job {}: chunk not written ({}); retrying", job->id,
                   st.error().message);
      rd.reset();  // reopened for the retry: storage may have been reopened meanwhile
      idle(options_.idle_poll_ms);
      continue;
    }
    if (options_.pause_between_ms > 0) idle(options_.pause_between_ms);
  }
}

}  // namespace plumb::daemon
