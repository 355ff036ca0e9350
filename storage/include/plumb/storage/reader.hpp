// SPDX-License-Identifier: Apache-2.0
// Read side of the database: a connection of its own (WAL readers never block the writer).
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "plumb/storage/sqlite.hpp"
#include "plumb/storage/types.hpp"

namespace plumb::storage {

// One Reader per thread (the connection is opened with SQLITE_OPEN_NOMUTEX).
class Reader {
 public:
  static SqlResult<Reader> open(const std::filesystem::path& db_path, const std::string& vfs = {});

  SqlResult<std::optional<StoredSample>> latest(const std::string& sensor_id);
  // Raw samples with from_utc_ns <= utc_ns < to_utc_ns, oldest first, at most limit.
  SqlResult<std::vector<StoredSample>> samples(const std::string& sensor_id,
                                               std::int64_t from_utc_ns, std::int64_t to_utc_ns,
                                               std::int64_t limit = -1);
  // About max_points points over [from, to): raw samples when the span holds few enough,
  // else minute or hour rollups, merged into buckets of (to - from) / max_points.
  SqlResult<History> history(const std::string& sensor_id, std::int64_t from_utc_ns,
                             std::int64_t to_utc_ns, std::int64_t max_points);
  // Stored rollup rows of one period (60 or 3600 s) with start in [from, to).
  SqlResult<std::vector<RollupRow>> rollups(const std::string& sensor_id, std::int64_t period_s,
                                            std::int64_t from_utc_ns, std::int64_t to_utc_ns);
  SqlResult<std::vector<StoredEvent>> events(std::int64_t from_utc_ns, std::int64_t to_utc_ns,
                                             std::int64_t limit = 1000);
  SqlResult<std::vector<Calibration>> calibrations(const std::string& sensor_id);
  SqlResult<std::vector<CalibrationActivation>> activations(const std::string& sensor_id);
  // The active calibration id (0 = none).
  SqlResult<std::int64_t> active_calibration(const std::string& sensor_id);
  SqlResult<std::vector<SensorInfo>> sensors();
  SqlResult<std::vector<TowerValue>> tower_values(const std::string& tower_id,
                                                  std::int64_t from_utc_ns, std::int64_t to_utc_ns);
  // A tower's reference epochs (docs/conventions.md §5), oldest first; the last is current.
  SqlResult<std::vector<TowerReference>> tower_references(const std::string& tower_id);
  // The current (newest) reference of a tower; nullopt when none was set.
  SqlResult<std::optional<TowerReference>> tower_reference(const std::string& tower_id);
  // The stored tower values (levels 1..n) nearest utc_ns, at most tolerance_ns away, as an
  // unstored reference (id 0); nullopt when there are none that near.
  SqlResult<std::optional<TowerReference>> tower_values_near(const std::string& tower_id,
                                                             std::int64_t utc_ns,
                                                             std::int64_t tolerance_ns);
  // Per-level means of the stored tower values in [from, to), in buckets of step_ns from
  // `from`; empty buckets are left out.
  SqlResult<std::vector<TowerBucket>> tower_buckets(const std::string& tower_id,
                                                    std::int64_t from_utc_ns,
                                                    std::int64_t to_utc_ns, std::int64_t step_ns);
  // Every stored alarm state (docs/alarms.md "Restart"), by id.
  SqlResult<std::vector<AlarmStateRow>> alarm_states();
  SqlResult<std::vector<CalibrationSession>> sessions(const std::string& sensor_id);
  SqlResult<std::vector<SessionReading>> session_readings(std::int64_t session_id);
  // One session by id (any sensor), nullopt when there is none.
  SqlResult<std::optional<CalibrationSession>> session(std::int64_t session_id);
  // Every session of every sensor, oldest first.
  SqlResult<std::vector<CalibrationSession>> all_sessions();
  SqlResult<std::vector<SessionMark>> session_marks(std::int64_t session_id);
  // Files of a session, oldest first; with_content false leaves content empty.
  SqlResult<std::vector<SessionFile>> session_files(std::int64_t session_id, bool with_content);
  // Reprocess jobs, oldest first (sensor empty: all).
  SqlResult<std::vector<ReprocessJob>> reprocess_jobs(const std::string& sensor_id);
  // CSV with the names of docs/conventions.md §7; time as ISO 8601 UTC with Z.
  SqlStatus export_csv(const std::string& sensor_id, std::int64_t from_utc_ns,
                       std::int64_t to_utc_ns, std::ostream& out);

  Db& db() noexcept { return db_; }

 private:
  explicit Reader(Db db) : db_(std::move(db)) {}
  SqlResult<std::optional<std::int64_t>> sensor_key(const std::string& sensor_id);
  Db db_;
};

// "2026-12-12T21:30:00.123Z": plumb::format_rfc3339_utc_ms (plumb/time_text.hpp), the one
// machine format of times (docs/conventions.md §8).
std::string format_utc_ns(std::int64_t utc_ns);

}  // namespace plumb::storage
