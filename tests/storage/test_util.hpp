// SPDX-License-Identifier: Apache-2.0
// Helpers shared by the storage tests: scratch directories and synthetic samples.
#pragma once

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <functional>
#include <random>
#include <string>

#include "plumb/storage/types.hpp"
#include "plumb/storage/writer.hpp"
#include "temp_dir.hpp"
#include "wait.hpp"

namespace plumb::storage::test {

// Test data is dated 2025; the default retention (relative to the wall clock) would prune it.
template <class Options>
Options without_retention(Options o) {
  o.retention.raw_keep_s = 0;
  o.retention.minute_keep_s = 0;
  o.retention.hour_keep_s = 0;
  return o;
}

// Writer options on `db` committing batches of at most 100 samples after `batch_max_delay`,
// named `boot_id`, without retention.
inline WriterOptions batched_options(const std::filesystem::path& db, const std::string& boot_id,
                                     std::chrono::milliseconds batch_max_delay) {
  WriterOptions o;
  o.db_path = db;
  o.batch_max_items = 100;
  o.batch_max_delay = batch_max_delay;
  o.boot_id = boot_id;
  return without_retention(o);
}

// Polls `pred` every 2 ms until it holds; false after `timeout`.
inline bool wait_for(const std::function<bool()>& pred, std::chrono::milliseconds timeout) {
  return plumb::testing::eventually(pred, timeout, std::chrono::milliseconds(2));
}

// A fresh directory under /tmp (plumb::testing::TempDir), removed with everything in it at
// scope exit; path() as a std::filesystem::path, and the database file in it.
class ScratchDir {
 public:
  [[nodiscard]] std::filesystem::path path() const { return dir_.path(); }
  [[nodiscard]] std::filesystem::path db() const { return path() / "plumb.db"; }

 private:
  plumb::testing::TempDir dir_{"plumb-storage"};
};

inline constexpr std::int64_t kT0Ns = 1'765'000'000'000'000'000;  // 2025-12-06T05:46:40Z
inline constexpr std::int64_t kSecondNs = 1'000'000'000;

// A deterministic sample: sensor at 1 Hz from kT0Ns, values varying smoothly with i.
inline Sample make_sample(const std::string& sensor, std::int64_t i,
                          std::int64_t calibration_id = 1, std::int64_t step_ns = kSecondNs) {
  Sample s;
  s.sensor_id = sensor;
  s.time.utc_ns = kT0Ns + i * step_ns;
  s.time.mono_ns = 5'000'000'000 + i * step_ns + (i % 7);
  const double t = static_cast<double>(i);
  s.x_deg = 0.5 + 0.01 * std::sin(t / 50.0) + 1e-4 * static_cast<double>(i % 13);
  s.y_deg = -0.25 + 0.02 * std::cos(t / 70.0);
  if (calibration_id != 0) {
    CorrectedTilt c;
    c.xt_deg = s.x_deg + 0.0978;
    c.yt_deg = s.y_deg - 0.2199;
    c.tilt_deg = std::hypot(c.xt_deg, c.yt_deg);
    c.lean_azimuth_deg = 123.45;
    c.calibration_id = calibration_id;
    s.corrected = c;
  }
  s.temperature_c = 21.5 + 0.01 * static_cast<double>(i % 100);
  s.quality = (i % 97 == 0) ? 1u : 0u;  // an occasional out-of-range sample
  return s;
}

}  // namespace plumb::storage::test
