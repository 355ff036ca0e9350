// SPDX-License-Identifier: Apache-2.0
// Offline bulk loader: the writer's encoding and rollup merge in large unsynced transactions.
#include "plumb/storage/bulk.hpp"

#include "writer_db.hpp"

namespace plumb::storage {

struct BulkLoader::State {
  std::unique_ptr<Writer::Impl> impl;
  std::int64_t rows_per_commit = 0;
  std::int64_t rows = 0;
  BucketMap buckets;
  std::unordered_map<std::int64_t, std::int64_t> upto;  // rollup marks to advance
  bool in_tx = false;
};

BulkLoader::BulkLoader(std::unique_ptr<State> s) : s_(std::move(s)) {}

BulkLoader::~BulkLoader() {
  if (s_ && s_->impl && s_->in_tx) (void)s_->impl->db.exec("ROLLBACK");
}

SqlResult<std::unique_ptr<BulkLoader>> BulkLoader::open(const std::filesystem::path& db_path,
                                                        const std::string& boot_id,
                                                        std::int64_t rows_per_commit) {
  OpenReport report;
  auto db = open_for_writing(db_path, OpenOptions{}, report);
  if (!db) return unexpected(std::move(db).error());
  bool new_boot = false;
  auto impl = Writer::Impl::create(std::move(*db), boot_id, new_boot);
  if (!impl) return unexpected(std::move(impl).error());
  auto state = std::make_unique<State>();
  state->impl = std::move(*impl);
  state->rows_per_commit = rows_per_commit;
  // Offline load: no syncs and a large page cache; finish() restores synchronous=FULL.
  if (auto st = state->impl->db.exec("PRAGMA synchronous=OFF; PRAGMA cache_size=-262144"); !st) {
    return unexpected(std::move(st).error());
  }
  return std::unique_ptr<BulkLoader>(new BulkLoader(std::move(state)));
}

SqlStatus BulkLoader::add(const Sample& sample) {
  State& s = *s_;
  if (!s.in_tx) {
    if (auto st = s.impl->db.exec("BEGIN IMMEDIATE"); !st) return st;
    s.in_tx = true;
  }
  const Sample q = quantized(sample);
  auto key = s.impl->sensor_key(q.sensor_id);
  if (!key) return unexpected(std::move(key).error());
  auto inserted = s.impl->insert(q, *key);
  if (!inserted) return unexpected(std::move(inserted).error());
  if (*inserted) {
    accumulate(s.buckets[{*key, kMinuteS, bucket_start_s(q.time.utc_ns, kMinuteS)}], q);
    accumulate(s.buckets[{*key, kHourS, bucket_start_s(q.time.utc_ns, kHourS)}], q);
    auto& u = s.upto[*key];
    u = std::max(u, q.time.utc_ns + 1);
  }
  if (++s.rows % s.rows_per_commit == 0) return flush();
  return {};
}

SqlStatus BulkLoader::flush() {
  State& s = *s_;
  // Every loaded sample is rolled up at once (with the writer's pending ones, if a crashed
  // writer left any), and the rollup marks move past them (docs/storage.md §3).
  std::unordered_map<std::int64_t, std::int64_t> upto;
  if (s.in_tx) {
    if (auto st = s.impl->flush_rollups(&s.buckets, &s.upto, upto); !st) return st;
  }
  s.buckets.clear();
  s.upto.clear();
  if (s.in_tx) {
    if (auto st = s.impl->db.exec("COMMIT"); !st) return st;
    s.in_tx = false;
    s.impl->on_commit();
    s.impl->rollups_flushed(upto);
  }
  return {};
}

SqlStatus BulkLoader::finish() {
  if (!s_->in_tx && !s_->buckets.empty()) {
    if (auto st = s_->impl->db.exec("BEGIN IMMEDIATE"); !st) return st;
    s_->in_tx = true;
  }
  if (auto st = flush(); !st) return st;
  return s_->impl->db.exec("PRAGMA synchronous=FULL; PRAGMA wal_checkpoint(TRUNCATE)");
}

}  // namespace plumb::storage
