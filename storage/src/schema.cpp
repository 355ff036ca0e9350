// SPDX-License-Identifier: Apache-2.0
// Schema v1, forward migrations, and the checked open (quick_check, corrupt file moved aside).
#include "plumb/storage/schema.hpp"

#include <spdlog/spdlog.h>

#include <array>
#include <cerrno>
#include <cstring>
#include <ctime>
#include <system_error>

#include "plumb/time.hpp"
#include "plumb/time_text.hpp"

namespace plumb::storage {
namespace {

// Version 1. Column units are in docs/storage.md ("Representation"): angles in integer
// micro-degrees, azimuth in 0.01 deg, temperature in 0.01 degC, lengths in micrometres.
constexpr const char* kSchemaV1 = R"sql(
CREATE TABLE meta(key TEXT PRIMARY KEY, value TEXT NOT NULL) WITHOUT ROWID;
CREATE TABLE boots(
  id INTEGER PRIMARY KEY,
  boot_id TEXT NOT NULL,
  first_utc_ns INTEGER NOT NULL,
  utc_minus_mono_ns INTEGER NOT NULL,
  UNIQUE(boot_id, utc_minus_mono_ns));
CREATE TABLE sensors(
  id INTEGER PRIMARY KEY,
  name TEXT NOT NULL UNIQUE,
  config_json TEXT,
  state TEXT,
  updated_utc_ns INTEGER);
CREATE TABLE samples(
  sensor INTEGER NOT NULL,
  utc_ns INTEGER NOT NULL,
  mono_d_ns INTEGER NOT NULL,
  boot INTEGER NOT NULL,
  x_udeg INTEGER, y_udeg INTEGER,
  xt_udeg INTEGER, yt_udeg INTEGER, tilt_udeg INTEGER, az_cdeg INTEGER,
  temp_cc INTEGER,
  quality INTEGER NOT NULL,
  cal INTEGER,
  PRIMARY KEY(sensor, utc_ns)) WITHOUT ROWID;
CREATE TABLE rollups(
  sensor INTEGER NOT NULL,
  period_s INTEGER NOT NULL,
  bucket_s INTEGER NOT NULL,
  n INTEGER NOT NULL,
  x_mean REAL, x_m2 REAL, x_min REAL, x_max REAL,
  y_mean REAL, y_m2 REAL, y_min REAL, y_max REAL,
  nc INTEGER NOT NULL,
  xt_mean REAL, xt_m2 REAL, xt_min REAL, xt_max REAL,
  yt_mean REAL, yt_m2 REAL, yt_min REAL, yt_max REAL,
  PRIMARY KEY(sensor, period_s, bucket_s)) WITHOUT ROWID;
CREATE TABLE tower_values(
  tower TEXT NOT NULL,
  utc_ns INTEGER NOT NULL,
  level INTEGER NOT NULL,
  xt_udeg INTEGER, yt_udeg INTEGER,
  dx_t_um INTEGER, dy_t_um INTEGER, dn_um INTEGER, de_um INTEGER,
  PRIMARY KEY(tower, utc_ns, level)) WITHOUT ROWID;
CREATE TABLE calibrations(
  id INTEGER PRIMARY KEY,
  sensor INTEGER NOT NULL,
  model TEXT NOT NULL,
  parameters_json TEXT NOT NULL,
  provenance_json TEXT NOT NULL,
  applied_by TEXT NOT NULL,
  applied_utc_ns INTEGER NOT NULL);
CREATE TRIGGER calibrations_never_updated BEFORE UPDATE ON calibrations
  BEGIN SELECT RAISE(ABORT, 'calibrations are never overwritten'); END;
CREATE TRIGGER calibrations_never_deleted BEFORE DELETE ON calibrations
  BEGIN SELECT RAISE(ABORT, 'calibrations are never deleted'); END;
CREATE TABLE calibration_activations(
  id INTEGER PRIMARY KEY,
  sensor INTEGER NOT NULL,
  calibration INTEGER NOT NULL,
  activated_by TEXT NOT NULL,
  utc_ns INTEGER NOT NULL,
  reason TEXT NOT NULL);
CREATE INDEX calibration_activations_by_sensor ON calibration_activations(sensor, id);
CREATE TABLE calibration_sessions(
  id INTEGER PRIMARY KEY,
  sensor INTEGER NOT NULL,
  start_utc_ns INTEGER NOT NULL,
  end_utc_ns INTEGER NOT NULL DEFAULT 0,
  label TEXT NOT NULL);
CREATE TABLE session_readings(
  session INTEGER NOT NULL,
  utc_ns INTEGER NOT NULL,
  mono_ns INTEGER NOT NULL,
  x_udeg INTEGER, y_udeg INTEGER,
  temp_cc INTEGER,
  quality INTEGER NOT NULL,
  PRIMARY KEY(session, utc_ns)) WITHOUT ROWID;
CREATE TABLE events(
  id INTEGER PRIMARY KEY,
  utc_ns INTEGER NOT NULL,
  mono_ns INTEGER NOT NULL,
  kind TEXT NOT NULL,
  sensor TEXT NOT NULL,
  detail TEXT NOT NULL);
CREATE INDEX events_by_time ON events(utc_ns);
INSERT INTO meta(key, value) VALUES ('angle_units_per_deg', '1000000'),
  ('azimuth_units_per_deg', '100'), ('temp_units_per_c', '100'), ('length_units_per_m', '1000000');
)sql";

// Version 2 (docs/storage.md §2, §3 "Pages a commit touches"): samples clustered by time,
// so that a commit appends to the rightmost leaves instead of one leaf per sensor, and the
// rollup marks: rollups hold exactly the samples of a sensor with utc_ns < upto_utc_ns; the
// later ones are accumulated in memory and written once per rollup flush. A v1 file's
// rollups were complete, so its marks start after each sensor's last sample.
constexpr const char* kSchemaV2 = R"sql(
CREATE TABLE samples_v2(
  sensor INTEGER NOT NULL,
  utc_ns INTEGER NOT NULL,
  mono_d_ns INTEGER NOT NULL,
  boot INTEGER NOT NULL,
  x_udeg INTEGER, y_udeg INTEGER,
  xt_udeg INTEGER, yt_udeg INTEGER, tilt_udeg INTEGER, az_cdeg INTEGER,
  temp_cc INTEGER,
  quality INTEGER NOT NULL,
  cal INTEGER,
  PRIMARY KEY(utc_ns, sensor)) WITHOUT ROWID;
INSERT INTO samples_v2 SELECT sensor, utc_ns, mono_d_ns, boot, x_udeg, y_udeg, xt_udeg, yt_udeg,
  tilt_udeg, az_cdeg, temp_cc, quality, cal FROM samples ORDER BY utc_ns, sensor;
DROP TABLE samples;
ALTER TABLE samples_v2 RENAME TO samples;
CREATE TABLE rollup_marks(
  sensor INTEGER PRIMARY KEY,
  upto_utc_ns INTEGER NOT NULL);
INSERT INTO rollup_marks(sensor, upto_utc_ns)
  SELECT sensor, MAX(utc_ns) + 1 FROM samples GROUP BY sensor;
)sql";

// Tables of the field calibration workflow (issue 11; docs/storage.md §2): marks, job files
// and reprocess jobs; the towers' reference epochs (tower_references, conventions.md
// §5); and the alarms' states (alarm_states, docs/alarms.md "Restart"). Created with CREATE TABLE
// IF NOT EXISTS after the versioned migrations, on every open, in one transaction: they only add
// tables, so a file of any schema version gets them without a version bump (another branch may bump
// the version for the samples layout; both compose). A later version may fold them into a
// migration.
constexpr const char* kWorkflowTables = R"sql(
CREATE TABLE IF NOT EXISTS session_marks(
  session INTEGER NOT NULL,
  seq INTEGER NOT NULL,
  utc_ns INTEGER NOT NULL,
  note TEXT NOT NULL,
  PRIMARY KEY(session, seq)) WITHOUT ROWID;
CREATE TABLE IF NOT EXISTS session_files(
  id INTEGER PRIMARY KEY,
  session INTEGER NOT NULL,
  name TEXT NOT NULL,
  format TEXT NOT NULL,
  options_json TEXT NOT NULL,
  sha256 TEXT NOT NULL,
  content BLOB NOT NULL,
  added_by TEXT NOT NULL,
  added_utc_ns INTEGER NOT NULL,
  result_json TEXT NOT NULL);
CREATE INDEX IF NOT EXISTS session_files_by_session ON session_files(session, id);
CREATE TABLE IF NOT EXISTS reprocess_jobs(
  id INTEGER PRIMARY KEY,
  sensor TEXT NOT NULL,
  calibration INTEGER NOT NULL,
  from_utc_ns INTEGER NOT NULL,
  to_utc_ns INTEGER NOT NULL,
  next_utc_ns INTEGER NOT NULL,
  done_rows INTEGER NOT NULL,
  total_rows INTEGER NOT NULL,
  state TEXT NOT NULL,
  started_utc_ns INTEGER NOT NULL,
  updated_utc_ns INTEGER NOT NULL,
  error TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS tower_references(
  id INTEGER PRIMARY KEY,
  tower TEXT NOT NULL,
  epoch_utc_ns INTEGER NOT NULL,
  values_utc_ns INTEGER NOT NULL,
  set_utc_ns INTEGER NOT NULL,
  set_by TEXT NOT NULL);
CREATE INDEX IF NOT EXISTS tower_references_by_tower ON tower_references(tower, id);
CREATE TABLE IF NOT EXISTS tower_reference_levels(
  reference INTEGER NOT NULL,
  level INTEGER NOT NULL,
  xt_udeg INTEGER NOT NULL,
  yt_udeg INTEGER NOT NULL,
  PRIMARY KEY(reference, level)) WITHOUT ROWID;
CREATE TRIGGER IF NOT EXISTS tower_references_never_updated BEFORE UPDATE ON tower_references
  BEGIN SELECT RAISE(ABORT, 'tower references are never overwritten'); END;
CREATE TABLE IF NOT EXISTS uplink_cursors(
  uplink TEXT NOT NULL,
  stream TEXT NOT NULL,
  key_utc_ns INTEGER NOT NULL,
  key_sub INTEGER NOT NULL,
  updated_utc_ns INTEGER NOT NULL,
  PRIMARY KEY(uplink, stream)) WITHOUT ROWID;
CREATE TABLE IF NOT EXISTS alarm_states(
  id TEXT PRIMARY KEY,
  kind TEXT NOT NULL,
  severity TEXT NOT NULL,
  acknowledged INTEGER NOT NULL,
  acknowledged_by TEXT NOT NULL,
  reason TEXT NOT NULL,
  value REAL,
  limit_value REAL NOT NULL,
  unit TEXT NOT NULL,
  since_utc_ns INTEGER NOT NULL,
  updated_utc_ns INTEGER NOT NULL) WITHOUT ROWID;
)sql";

struct Migration {
  int to_version;
  const char* sql;
};
// Migration i takes user_version to_version-1 to to_version. Append, never edit: fixture
// databases of every earlier version live in tests/storage/fixtures/.
constexpr std::array<Migration, 2> kMigrations{{{1, kSchemaV1}, {2, kSchemaV2}}};
static_assert(kMigrations.back().to_version == kSchemaVersion);

std::string utc_stamp() { return format_compact_utc(utc_ns()); }

bool is_corruption(int code) {
  return (code & 0xff) == SQLITE_CORRUPT || (code & 0xff) == SQLITE_NOTADB;
}

// Renames path (and its -wal) aside; the -shm is only an index and is removed.
SqlResult<std::filesystem::path> move_aside(const std::filesystem::path& path) {
  std::filesystem::path target = path;
  target += ".corrupt-" + utc_stamp();
  for (int i = 1; std::filesystem::exists(target); ++i) {
    target = path;
    target += ".corrupt-" + utc_stamp() + "-" + std::to_string(i);
  }
  std::error_code ec;
  std::filesystem::rename(path, target, ec);
  if (ec) return sql_fail(SQLITE_IOERR, "rename " + path.string() + ": " + ec.message());
  auto wal = path;
  wal += "-wal";
  if (std::filesystem::exists(wal)) {
    auto wal_target = target;
    wal_target += "-wal";
    std::filesystem::rename(wal, wal_target, ec);
  }
  auto shm = path;
  shm += "-shm";
  std::filesystem::remove(shm, ec);
  return target;
}

SqlResult<Db> open_checked(const std::filesystem::path& path, const OpenOptions& options,
                           OpenReport& report) {
  const bool existed = std::filesystem::exists(path);
  auto db = Db::open(path.string(),
                     SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX, options.vfs);
  if (!db) return db;
  sqlite3_busy_timeout(db->get(), options.busy_timeout_ms);
  if (existed) {
    auto qc = check_integrity(*db, /*quick=*/true);
    if (!qc) {
      if (is_corruption(qc.error().code)) {
        report.corruption = qc.error().message;
        return sql_fail(SQLITE_CORRUPT, qc.error().message);
      }
      return unexpected(std::move(qc).error());
    }
    // quick_check reports pages it could not read as text rows; that is an I/O fault (retry
    // later), not proof of corruption (the power-cut test found this).
    if (qc->find("error code=") != std::string::npos) {
      return sql_fail(SQLITE_IOERR_READ, "quick_check could not read: " + *qc);
    }
    if (*qc != "ok") {
      report.corruption = *qc;
      return sql_fail(SQLITE_CORRUPT, "quick_check: " + *qc);
    }
  } else {
    report.created = true;
  }
  // auto_vacuum must be chosen before the first table exists; INCREMENTAL lets retention
  // give pages back to the file system in small steps (PRAGMA incremental_vacuum).
  auto pages = db->query_int("PRAGMA page_count");
  if (!pages) return unexpected(std::move(pages).error());
  if (*pages == 0) {
    if (auto st = db->exec("PRAGMA auto_vacuum=INCREMENTAL"); !st)
      return unexpected(std::move(st).error());
  }
  // "Write-Ahead Logging" (sqlite.org/wal.html): readers do not block the writer and the
  // writer does not block readers; a commit is one append to the -wal file.
  auto mode = db->query_text("PRAGMA journal_mode=WAL");
  if (!mode) return unexpected(std::move(mode).error());
  if (*mode != "wal")
    return sql_fail(SQLITE_CANTOPEN, "journal_mode=WAL refused (got " + *mode + ")");
  // "PRAGMA synchronous" (sqlite.org/pragma.html#pragma_synchronous): in WAL mode FULL adds
  // a sync of the WAL after each commit, so a committed transaction survives power loss;
  // NORMAL may roll back the last commits after a power loss.
  if (auto st =
          db->exec(options.synchronous_full ? "PRAGMA synchronous=FULL" : "PRAGMA synchronous=OFF");
      !st) {
    return unexpected(std::move(st).error());
  }
  // Debian builds SQLite with SECURE_DELETE; FAST zeroes freed content only where that
  // costs no extra I/O, so retention does not double the writes to the SD card.
  if (auto st = db->exec("PRAGMA secure_delete=FAST"); !st)
    return unexpected(std::move(st).error());
  // The writer's page cache, bounded at 1 MiB (docs/storage.md "Memory"). Every page a
  // commit writes stays in the cache, so SQLite's default of 2 MiB fills at the rate the
  // file grows: in the soak (bench/README.md "soak") that was most of the RSS growth after
  // warm-up. A commit touches the right edge of a few B-trees, far less than 1 MiB.
  if (auto st = db->exec("PRAGMA cache_size=-1024"); !st) return unexpected(std::move(st).error());
  if (options.max_page_count > 0) {
    const std::string sql = "PRAGMA max_page_count=" + std::to_string(options.max_page_count);
    if (auto st = db->exec(sql.c_str()); !st) return unexpected(std::move(st).error());
  }
  auto before = db->query_int("PRAGMA user_version");
  if (!before) return unexpected(std::move(before).error());
  if (auto st = migrate(*db); !st) return unexpected(std::move(st).error());
  if (*before != kSchemaVersion) report.migrated_from = static_cast<int>(*before);
  return db;
}

}  // namespace

SqlResult<std::string> check_integrity(Db& db, bool quick) {
  auto st = db.prepare(quick ? "PRAGMA quick_check(1)" : "PRAGMA integrity_check(1)", false);
  if (!st) return unexpected(std::move(st).error());
  const int rc = st->step();
  if (rc == SQLITE_ROW) return st->col_text(0);
  if (rc == SQLITE_DONE) return std::string("ok");
  return unexpected(db.error(quick ? "quick_check" : "integrity_check"));
}

SqlStatus migrate(Db& db) {
  auto version = db.query_int("PRAGMA user_version");
  if (!version) return unexpected(std::move(version).error());
  if (*version > kSchemaVersion) {
    return sql_fail(SQLITE_MISMATCH, "database schema version " + std::to_string(*version) +
                                         " is newer than this build's " +
                                         std::to_string(kSchemaVersion));
  }
  for (const auto& m : kMigrations) {
    if (m.to_version <= *version) continue;
    Transaction tx(db);
    if (auto st = tx.begin_immediate(); !st) return st;
    if (auto st = db.exec(m.sql); !st) return st;
    const std::string set = "PRAGMA user_version=" + std::to_string(m.to_version);
    if (auto st = db.exec(set.c_str()); !st) return st;
    if (auto st = tx.commit(); !st) return st;
    spdlog::info("storage: schema migrated to version {}", m.to_version);
  }
  // Cheap when they exist: one read of sqlite_schema per statement.
  Transaction tx(db);
  if (auto st = tx.begin_immediate(); !st) return st;
  if (auto st = db.exec(kWorkflowTables); !st) return st;
  return tx.commit();
}

SqlResult<Db> open_for_writing(const std::filesystem::path& path, const OpenOptions& options,
                               OpenReport& report) {
  report = OpenReport{};
  auto db = open_checked(path, options, report);
  if (db || !is_corruption(db.error().code)) return db;
  // Never overwrite a damaged file: it may still hold data worth recovering by hand.
  const std::string why = db.error().message;
  auto moved = move_aside(path);
  if (!moved) return unexpected(std::move(moved).error());
  spdlog::error("storage: {} is corrupt ({}); moved aside to {}", path.string(), why,
                moved->string());
  const std::string corruption = report.corruption.empty() ? why : report.corruption;
  auto fresh = open_checked(path, options, report);
  report.moved_aside = *moved;
  report.corruption = corruption;
  return fresh;
}

SqlResult<Db> open_for_reading(const std::filesystem::path& path, const std::string& vfs) {
  auto db = Db::open(path.string(), SQLITE_OPEN_READONLY | SQLITE_OPEN_NOMUTEX, vfs);
  if (!db) return db;
  sqlite3_busy_timeout(db->get(), 2000);
  // 1 MiB page cache per reader (SQLite's default is 2 MiB; this was 8 MiB). The daemon
  // keeps a reader per socket lane plus the runtime's, and each cache fills with every page
  // it has read, so their sum is the bound on SQLite's share of RSS (docs/storage.md
  // "Memory"). A page not cached is one pread from the kernel's page cache.
  if (auto st = db->exec("PRAGMA cache_size=-1024"); !st) return unexpected(std::move(st).error());
  return db;
}

}  // namespace plumb::storage
