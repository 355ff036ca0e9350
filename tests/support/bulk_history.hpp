// SPDX-License-Identifier: Apache-2.0
// Test support: a long 1 Hz history of one sensor written straight into a database with
// plumb::storage::BulkLoader (the writer's encoding and rollups), for the tests that need
// more rows than a run could poll (export, reprocess). Header-only: it uses plumb::storage,
// which only the tests that include it link.
#pragma once

#include <cmath>
#include <cstdint>
#include <string>

#include "plumb/storage/bulk.hpp"

namespace plumb::testing {

// Sample i of the history, on the storage's 1e-6 deg grid so that it is stored exactly.
inline double history_x_deg(std::int64_t i) {
  return std::round((0.05 + 0.01 * std::sin(static_cast<double>(i) / 600.0)) * 1e6) / 1e6;
}
inline double history_y_deg(std::int64_t i) {
  return std::round((-0.03 + 0.02 * std::cos(static_cast<double>(i) / 900.0)) * 1e6) / 1e6;
}

// Writes `rows` samples of `sensor_id` (boot "bulk-boot", 20 degC) into `db_path`, sample i
// at start_utc_ns + i s (mono 1 s + i s) with history_x_deg(i) / history_y_deg(i), as stored
// before any calibration (the nominal correction, calibration 0). "" or the error's message.
inline std::string load_history(const std::string& db_path, const std::string& sensor_id,
                                std::int64_t start_utc_ns, std::int64_t rows) {
  constexpr std::int64_t kSecondNs = 1'000'000'000;
  auto bulk = plumb::storage::BulkLoader::open(db_path, "bulk-boot", 200'000);
  if (!bulk) return bulk.error().message;
  plumb::storage::Sample s;
  s.sensor_id = sensor_id;
  s.temperature_c = 20.0;
  for (std::int64_t i = 0; i < rows; ++i) {
    s.time.utc_ns = start_utc_ns + i * kSecondNs;
    s.time.mono_ns = kSecondNs + i * kSecondNs;
    s.x_deg = history_x_deg(i);
    s.y_deg = history_y_deg(i);
    s.corrected =
        plumb::storage::CorrectedTilt{s.x_deg, s.y_deg, std::hypot(s.x_deg, s.y_deg), 0.0, 0};
    if (auto st = (*bulk)->add(s); !st) return st.error().message;
  }
  if (auto st = (*bulk)->finish(); !st) return st.error().message;
  return "";
}

}  // namespace plumb::testing
