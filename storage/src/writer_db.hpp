// SPDX-License-Identifier: Apache-2.0
// The writer's connection: prepared statements and the SQL of every write (internal header).
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <tuple>
#include <unordered_map>

#include "plumb/storage/rollup.hpp"
#include "plumb/storage/schema.hpp"
#include "plumb/storage/sqlite.hpp"
#include "plumb/storage/types.hpp"
#include "plumb/storage/writer.hpp"
#include "wal_budget.hpp"

namespace plumb::storage {

// The values storage keeps, after scaled-integer quantisation (what a reader gets back).
Sample quantized(const Sample& s);

// Key of one rollup bucket: (sensor key, period_s, bucket start in s).
using BucketKey = std::tuple<std::int64_t, std::int64_t, std::int64_t>;
using BucketMap = std::map<BucketKey, BucketAcc>;

struct Writer::Impl {
  Db db;
  WalBudgetHook wal_hook;
  std::string boot_id;
  // The boots row samples refer to: one per kernel boot and wall-clock epoch. utc - mono
  // is constant within a boot until the wall clock is stepped; samples store only their
  // deviation from it, and a step of more than kClockStepNs starts a new row.
  std::int64_t boot_key = 0;
  std::int64_t utc_minus_mono_ns = 0;
  std::int64_t committed_boot_key = 0;  // restored when a transaction rolls back
  std::int64_t committed_utc_minus_mono_ns = 0;
  static constexpr std::int64_t kClockStepNs = 1'000'000'000;
  std::unordered_map<std::string, std::int64_t> sensor_keys;  // cleared on rollback
  std::unordered_map<std::int64_t, std::pair<std::int64_t, std::int64_t>>
      open_sessions;  // sensor -> (session, start)

  // Rollups not yet written (docs/storage.md §3 "Rollups"): the rollups table holds exactly
  // the samples of a sensor with utc_ns < marks[sensor] (table rollup_marks); later samples
  // are accumulated here and written at the next rollup flush. Recomputed from the samples
  // at open (load_rollup_state), so a crash loses none of them.
  BucketMap pending_rollups;
  std::unordered_map<std::int64_t, std::int64_t> pending_upto;  // sensor -> last utc_ns + 1
  std::unordered_map<std::int64_t, std::int64_t> marks;         // committed rollup_marks
  std::size_t pending_samples = 0;

  Stmt insert_boot, insert_sample, insert_sensor_name, select_sensor_key, upsert_sensor,
      insert_event, insert_tower, select_rollup, upsert_rollup, insert_session_reading, upsert_mark;

  // Prepares statements and registers the boot; new_boot says whether it was unseen.
  static SqlResult<std::unique_ptr<Impl>> create(Db db, const std::string& boot_id, bool& new_boot);

  SqlResult<std::int64_t> sensor_key(const std::string& name);
  // Called after COMMIT / after a rollback, to keep in-memory ids in step with the file.
  void on_commit() noexcept;
  void on_rollback() noexcept;
  // The boots row for a sample taken at t (a new one after a wall-clock step).
  SqlStatus follow_clock(const Timestamp& t);
  // Inserts the (already quantised) sample; false if (sensor, utc_ns) was already stored.
  SqlResult<bool> insert(const Sample& s, std::int64_t sensor);
  SqlStatus insert(const Event& e);
  SqlStatus insert(const SensorInfo& s);
  SqlStatus insert(const TowerValue& t);
  SqlStatus insert(const UplinkCursor& c);  // uplink_cursor.cpp
  // Merges a partial aggregate into the stored bucket (read, merge, write).
  SqlStatus merge_rollup(const BucketKey& key, const BucketAcc& acc);
  // Recomputes minute and hour rollups of [from_s, to_s) (hour aligned) from samples.
  SqlStatus rebuild_rollups(std::int64_t sensor, std::int64_t from_s, std::int64_t to_s);
  SqlStatus load_open_sessions();
  // Loads rollup_marks and accumulates the samples at or after each sensor's mark.
  SqlStatus load_rollup_state();
  SqlStatus write_marks(const std::unordered_map<std::int64_t, std::int64_t>& marks);
  // Writes the pending rollups merged with `extra` (may be null) and advances the marks, in
  // the caller's transaction; after its COMMIT call rollups_flushed(upto).
  SqlStatus flush_rollups(const BucketMap* extra,
                          const std::unordered_map<std::int64_t, std::int64_t>* extra_upto,
                          std::unordered_map<std::int64_t, std::int64_t>& upto);
  void rollups_flushed(const std::unordered_map<std::int64_t, std::int64_t>& upto);

  SqlResult<std::int64_t> add_calibration(const Calibration& c);
  SqlStatus activate(std::int64_t sensor, std::int64_t calibration, const std::string& who,
                     const std::string& reason, std::int64_t utc_ns);
  SqlStatus recorrect(std::int64_t sensor, const std::vector<Recorrection>& updates);
  // One retention step; returns rows deleted.
  // volume_rows: free space on the volume is short (docs/storage.md §4 "WAL budget"); at
  // least this many of the oldest raw samples go, all sensors at once, oldest first (the
  // newest time stamp is always kept).
  SqlResult<std::int64_t> prune_step(const RetentionOptions& r, std::int64_t now_utc_ns,
                                     std::int64_t volume_rows = 0);

  // calibration_export.cpp (docs/storage.md §6).
  // Writes every calibration and activation to json_path (versioned: the file replaced is
  // kept as json_path.1 ...; see there). Returns a note worth an event, or "".
  SqlResult<std::string> export_calibrations(const std::filesystem::path& json_path);
  // Restores calibrations and activations, with their ids, from the newest usable export
  // (json_path, then json_path.1, ...) into this (new, empty) database, in one transaction.
  void restore_calibrations(const std::filesystem::path& json_path, RecoveryReport& report);
  // The active calibration of every sensor that has one (its last activation, not 0).
  SqlResult<std::vector<Calibration>> active_calibrations();
};

}  // namespace plumb::storage
