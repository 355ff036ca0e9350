// SPDX-License-Identifier: Apache-2.0
// The writer's rollups (docs/storage.md §3 "Rollups"; writer_db.hpp): the pending
// aggregates restored at open, their flush with the rollup marks, merges into stored buckets,
// and rebuilds of a recorrected span from its samples.
#include <spdlog/spdlog.h>

#include <algorithm>

#include "plumb/storage/codec.hpp"
#include "sample_row.hpp"
#include "writer_db.hpp"

namespace plumb::storage {

using namespace codec;

namespace {

void bind_axis(Stmt& st, int first, const AxisAcc& a) {
  if (a.n == 0) {
    for (int i = 0; i < 4; ++i) st.bind_null(first + i);
    return;
  }
  st.bind(first, a.mean);
  st.bind(first + 1, a.m2);
  st.bind(first + 2, a.min);
  st.bind(first + 3, a.max);
}

}  // namespace

SqlStatus Writer::Impl::load_rollup_state() {
  marks.clear();
  pending_rollups.clear();
  pending_upto.clear();
  pending_samples = 0;
  std::int64_t lowest = std::numeric_limits<std::int64_t>::max();
  auto loaded = db.for_each_row("SELECT sensor, upto_utc_ns FROM rollup_marks", std::tuple{},
                                "load rollup marks", [&](const Stmt& row) {
                                  marks[row.col_int(0)] = row.col_int(1);
                                  lowest = std::min(lowest, row.col_int(1));
                                });
  if (!loaded) return loaded;
  if (marks.empty()) return {};
  // Samples committed after the last rollup flush (a crash or power cut): back into memory.
  auto recovered = db.for_each_row(
      std::string(kSampleSelect) + "WHERE s.utc_ns >= ?1", std::tuple{lowest},
      "recover pending rollups", [&](const Stmt& row) {
        const std::int64_t sensor = row.col_int(13);
        const auto m = marks.find(sensor);
        const std::int64_t utc = row.col_int(0);
        if (m == marks.end() || utc < m->second) return;
        const StoredSample s = decode_sample_row(row, {});
        accumulate(pending_rollups[{sensor, kMinuteS, bucket_start_s(utc, kMinuteS)}], s.sample);
        accumulate(pending_rollups[{sensor, kHourS, bucket_start_s(utc, kHourS)}], s.sample);
        auto& up = pending_upto[sensor];
        up = std::max(up, utc + 1);
        ++pending_samples;
      });
  if (!recovered) return recovered;
  if (pending_samples > 0) {
    spdlog::info("storage: {} samples after the last rollup flush taken back into the rollups",
                 pending_samples);
  }
  return {};
}

SqlStatus Writer::Impl::write_marks(const std::unordered_map<std::int64_t, std::int64_t>& m) {
  for (const auto& [sensor, upto] : m) {
    upsert_mark.bind(1, sensor);
    upsert_mark.bind(2, upto);
    auto r = db.run(upsert_mark, "upsert rollup mark");
    upsert_mark.reset();
    if (!r) return r;
  }
  return {};
}

SqlStatus Writer::Impl::flush_rollups(
    const BucketMap* extra, const std::unordered_map<std::int64_t, std::int64_t>* extra_upto,
    std::unordered_map<std::int64_t, std::int64_t>& upto) {
  upto = pending_upto;
  const BucketMap* all = &pending_rollups;
  BucketMap merged;
  if (extra != nullptr && !extra->empty()) {
    merged = pending_rollups;
    for (const auto& [key, acc] : *extra) merged[key].merge(acc);
    all = &merged;
  }
  if (extra_upto != nullptr) {
    for (const auto& [sensor, u] : *extra_upto) upto[sensor] = std::max(upto[sensor], u);
  }
  for (const auto& [key, acc] : *all) {
    if (acc.x.n == 0) continue;
    if (auto st = merge_rollup(key, acc); !st) return st;
  }
  return write_marks(upto);
}

void Writer::Impl::rollups_flushed(const std::unordered_map<std::int64_t, std::int64_t>& upto) {
  pending_rollups.clear();
  pending_upto.clear();
  pending_samples = 0;
  for (const auto& [sensor, u] : upto) marks[sensor] = std::max(marks[sensor], u);
}

SqlStatus Writer::Impl::merge_rollup(const BucketKey& key, const BucketAcc& acc) {
  BucketAcc merged;
  {
    Stmt& sel = select_rollup;
    sel.bind(1, std::get<0>(key));
    sel.bind(2, std::get<1>(key));
    sel.bind(3, std::get<2>(key));
    const int rc = sel.step();
    if (rc == SQLITE_ROW) {
      merged.x = read_axis(sel, 0, 1);
      merged.y = read_axis(sel, 0, 5);
      merged.xt = read_axis(sel, 9, 10);
      merged.yt = read_axis(sel, 9, 14);
    } else if (rc != SQLITE_DONE) {
      auto e = db.error("select rollup");
      sel.reset();
      return unexpected(std::move(e));
    }
    sel.reset();
  }
  merged.merge(acc);
  Stmt& up = upsert_rollup;
  up.bind(1, std::get<0>(key));
  up.bind(2, std::get<1>(key));
  up.bind(3, std::get<2>(key));
  up.bind(4, merged.x.n);
  bind_axis(up, 5, merged.x);
  bind_axis(up, 9, merged.y);
  up.bind(13, merged.xt.n);
  bind_axis(up, 14, merged.xt);
  bind_axis(up, 18, merged.yt);
  auto r = db.run(up, "upsert rollup");
  up.reset();
  return r;
}

SqlStatus Writer::Impl::rebuild_rollups(std::int64_t sensor, std::int64_t from_s,
                                        std::int64_t to_s) {
  auto deleted = db.exec_bound(
      "DELETE FROM rollups WHERE sensor=?1 AND period_s IN (60, 3600) AND bucket_s >= ?2 AND "
      "bucket_s < ?3",
      std::tuple{sensor, from_s, to_s}, "delete rollups");
  if (!deleted) return deleted;
  BucketMap buckets;
  auto scanned = db.for_each_row(
      std::string(kSampleSelect) + "WHERE s.sensor=?1 AND s.utc_ns >= ?2 AND s.utc_ns < ?3",
      std::tuple{sensor, from_s * 1'000'000'000, to_s * 1'000'000'000}, "scan samples for rollups",
      [&](const Stmt& row) {
        const StoredSample s = decode_sample_row(row, {});
        accumulate(buckets[{sensor, kMinuteS, bucket_start_s(s.sample.time.utc_ns, kMinuteS)}],
                   s.sample);
        accumulate(buckets[{sensor, kHourS, bucket_start_s(s.sample.time.utc_ns, kHourS)}],
                   s.sample);
      });
  if (!scanned) return scanned;
  for (const auto& [key, acc] : buckets) {
    if (acc.x.n == 0) continue;
    if (auto st = merge_rollup(key, acc); !st) return st;
  }
  return {};
}

}  // namespace plumb::storage
