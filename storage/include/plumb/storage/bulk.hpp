// SPDX-License-Identifier: Apache-2.0
// Offline bulk loading (imports, benchmark data): same encoding and rollups as the writer,
// without the writer thread and without syncs. Not crash-safe: a crash means load again.
#pragma once

#include <filesystem>
#include <memory>
#include <string>

#include "plumb/storage/sqlite.hpp"
#include "plumb/storage/types.hpp"

namespace plumb::storage {

class BulkLoader {
 public:
  // Opens or creates the database; samples are committed every rows_per_commit rows.
  static SqlResult<std::unique_ptr<BulkLoader>> open(const std::filesystem::path& db_path,
                                                     const std::string& boot_id,
                                                     std::int64_t rows_per_commit = 500'000);
  ~BulkLoader();
  BulkLoader(const BulkLoader&) = delete;
  BulkLoader& operator=(const BulkLoader&) = delete;

  SqlStatus add(const Sample& sample);
  // Commits the last rows and their rollups, and restores synchronous=FULL.
  SqlStatus finish();

  struct State;

 private:
  explicit BulkLoader(std::unique_ptr<State> s);
  SqlStatus flush();
  std::unique_ptr<State> s_;
};

}  // namespace plumb::storage
