// SPDX-License-Identifier: Apache-2.0
// Database schema (PRAGMA user_version), forward migrations and the checked open at start.
#pragma once

#include <filesystem>
#include <functional>
#include <string>

#include "plumb/storage/sqlite.hpp"

namespace plumb::storage {

// Version of the schema this build writes (PRAGMA user_version). Version 1 is the first.
inline constexpr int kSchemaVersion = 2;

// Applies every migration from the file's user_version up to kSchemaVersion, each in its
// own transaction. A file newer than this build is refused (never downgraded).
SqlStatus migrate(Db& db);

// What open_for_writing() did besides opening, for the event log.
struct OpenReport {
  bool created = false;               // a new file was started
  std::filesystem::path moved_aside;  // non-empty: a corrupt file was renamed to this
  std::string corruption;             // quick_check's complaint about that file
  int migrated_from = -1;             // user_version before migration (-1 = none needed)
};

struct OpenOptions {
  std::string vfs;               // empty = default VFS
  bool synchronous_full = true;  // PRAGMA synchronous=FULL (false only for the shim's control test)
  int busy_timeout_ms = 2000;
  std::int64_t max_page_count = 0;  // 0 = leave SQLite's default
};

// Opens (creating if needed) the database for the writer: quick_check, WAL, synchronous,
// migration. A file that fails quick_check (or is not a database) is renamed to
// "<name>.corrupt-<UTC>" with its -wal file and a new database is started; a locked or
// unwritable file is an error (the caller retries later).
SqlResult<Db> open_for_writing(const std::filesystem::path& path, const OpenOptions& options,
                               OpenReport& report);

// Opens a read connection (separate from the writer; never blocks it in WAL mode).
SqlResult<Db> open_for_reading(const std::filesystem::path& path, const std::string& vfs = {});

// "ok" or the first complaint of PRAGMA integrity_check (or quick_check when quick).
SqlResult<std::string> check_integrity(Db& db, bool quick);

}  // namespace plumb::storage
