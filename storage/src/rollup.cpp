// SPDX-License-Identifier: Apache-2.0
// Rollup accumulation rules shared by the writer's incremental path and range rebuilds.
#include "plumb/storage/rollup.hpp"

#include "plumb/reading.hpp"

namespace plumb::storage {

bool counts_in_rollups(const Sample& s) noexcept {
  return (s.quality & kQualityBadMask) == 0 && std::isfinite(s.x_deg) && std::isfinite(s.y_deg);
}

void accumulate(BucketAcc& acc, const Sample& s) noexcept {
  if (!counts_in_rollups(s)) return;
  acc.x.add(s.x_deg);
  acc.y.add(s.y_deg);
  if (s.corrected && std::isfinite(s.corrected->xt_deg) && std::isfinite(s.corrected->yt_deg)) {
    acc.xt.add(s.corrected->xt_deg);
    acc.yt.add(s.corrected->yt_deg);
  }
}

RollupRow to_row(const BucketAcc& acc, const std::string& sensor_id, std::int64_t period_s,
                 std::int64_t bucket_s) {
  RollupRow r;
  r.sensor_id = sensor_id;
  r.period_s = period_s;
  r.start_utc_ns = bucket_s * 1'000'000'000;
  r.count = acc.x.n;
  r.x = acc.x.stats();
  r.y = acc.y.stats();
  r.corrected_count = acc.xt.n;
  r.xt = acc.xt.stats();
  r.yt = acc.yt.stats();
  return r;
}

}  // namespace plumb::storage
