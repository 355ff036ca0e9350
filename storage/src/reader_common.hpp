// SPDX-License-Identifier: Apache-2.0
// What the read queries of reader.cpp and reader_history.cpp share (private to storage).
#pragma once

#include <cstdint>

#include "plumb/storage/rollup.hpp"
#include "plumb/storage/sqlite.hpp"
#include "sample_row.hpp"

namespace plumb::storage::detail {

inline constexpr std::int64_t kNsPerSecond = 1'000'000'000;
// How far before the newest rollup mark latest() scans all sensors' rows (docs/storage.md
// §5): the unflushed tail plus samples stamped up to this much before the last flush's
// newest one and committed after it (poll latency, retries; the queue keeps them in order).
inline constexpr std::int64_t kLatestTailMarginNs = 10 * 60 * kNsPerSecond;

inline constexpr const char* kRollupSelect =
    "SELECT bucket_s, n, x_mean, x_m2, x_min, x_max, y_mean, y_m2, y_min, y_max, nc, xt_mean, "
    "xt_m2, xt_min, xt_max, yt_mean, yt_m2, yt_min, yt_max FROM rollups "
    "WHERE sensor=?1 AND period_s=?2 AND bucket_s >= ?3 AND bucket_s < ?4 ORDER BY bucket_s";

inline BucketAcc read_bucket(const Stmt& st) {
  BucketAcc b;
  b.x = read_axis(st, 1, 2);
  b.y = read_axis(st, 1, 6);
  b.xt = read_axis(st, 10, 11);
  b.yt = read_axis(st, 10, 15);
  return b;
}

// Seconds bound for a rollup query over [from_ns, to_ns): buckets starting inside it.
inline std::int64_t ceil_s(std::int64_t ns) {
  std::int64_t s = ns / kNsPerSecond;
  if (s * kNsPerSecond < ns) ++s;
  return s;
}

}  // namespace plumb::storage::detail
