// SPDX-License-Identifier: Apache-2.0
// Reader::history: about N points over a span, from raw samples or rollups (reader.hpp,
// docs/storage.md §5 "History").
#include <algorithm>
#include <limits>
#include <optional>

#include "plumb/reading.hpp"
#include "plumb/storage/codec.hpp"
#include "plumb/storage/reader.hpp"
#include "plumb/storage/rollup.hpp"
#include "reader_common.hpp"

namespace plumb::storage {
namespace {

using detail::ceil_s;
using detail::kLatestTailMarginNs;
using detail::kNsPerSecond;
using detail::kRollupSelect;
using detail::read_bucket;

void add_id(std::vector<std::int64_t>& ids, std::int64_t id) {
  const auto it = std::lower_bound(ids.begin(), ids.end(), id);
  if (it == ids.end() || *it != id) ids.insert(it, id);
}

// The calibration active at each time, from the activation log (oldest first).
struct ActivationLog {
  std::vector<CalibrationActivation> a;
  [[nodiscard]] std::int64_t at(std::int64_t utc_ns) const {
    std::int64_t id = 0;
    for (const auto& x : a) {
      if (x.utc_ns <= utc_ns) id = x.calibration_id;
    }
    return id;
  }
  // Every calibration active at some time in [lo, hi).
  void over(std::int64_t lo, std::int64_t hi, std::vector<std::int64_t>& ids) const {
    add_id(ids, at(lo));
    for (const auto& x : a) {
      if (x.utc_ns > lo && x.utc_ns < hi) add_id(ids, x.calibration_id);
    }
  }
};

}  // namespace

SqlResult<History> Reader::history(const std::string& sensor_id, std::int64_t from, std::int64_t to,
                                   std::int64_t max_points) {
  History h;
  if (to <= from || max_points <= 0) return sql_fail(SQLITE_RANGE, "empty span or no points asked");
  const std::int64_t span = to - from;
  h.step_ns = std::max<std::int64_t>(1, (span + max_points - 1) / max_points);
  h.first_utc_ns = from;
  // The coarsest source that still has at least max_points/2 buckets over the span: the
  // rows read are then at most ~60 * 2 * max_points whatever the length of the history.
  const std::int64_t half = std::max<std::int64_t>(1, max_points / 2);
  if (span / (kHourS * kNsPerSecond) >= half) {
    h.source = HistorySource::hour;
  } else if (span / (kMinuteS * kNsPerSecond) >= half) {
    h.source = HistorySource::minute;
  } else {
    h.source = HistorySource::raw;
  }
  auto key = sensor_key(sensor_id);
  if (!key) return unexpected(std::move(key).error());
  if (!*key) return h;
  const std::int64_t period = h.source == HistorySource::hour ? kHourS : kMinuteS;

  // The first raw sample in [lo, hi) (samples are clustered by time: the scan stops at it).
  auto first_raw = [&](std::int64_t lo, std::int64_t hi) -> SqlResult<std::optional<std::int64_t>> {
    return db_.first_row(
        "SELECT utc_ns FROM samples WHERE sensor=?1 AND utc_ns >= ?2 AND utc_ns < ?3 "
        "ORDER BY utc_ns LIMIT 1",
        std::tuple{**key, lo, hi}, "history (first sample)",
        [](const Stmt& row) { return row.col_int(0); });
  };
  // The buckets start at the first sample of the span, not at `from`: a history asked from
  // before the daemon started (or before the sensor's first sample) does not begin with an
  // empty or partial bucket (issue 13). With rollups, the first rollup row's bucket is
  // searched for its first raw sample; when retention removed the raw rows, the bucket's
  // start is the best bound there is.
  std::optional<std::int64_t> first;
  if (h.source != HistorySource::raw) {
    auto bucket_s =
        db_.first_row(std::string(kRollupSelect) + " LIMIT 1",
                      std::tuple{**key, period, ceil_s(from) - period + 1, ceil_s(to)},
                      "history (first rollup)", [](const Stmt& row) { return row.col_int(0); });
    if (!bucket_s) return unexpected(std::move(bucket_s).error());
    if (*bucket_s) {
      const std::int64_t b0 = std::max(from, **bucket_s * kNsPerSecond);
      const std::int64_t b1 = std::min(to, (**bucket_s + period) * kNsPerSecond);
      auto f = first_raw(b0, b1);
      if (!f) return unexpected(std::move(f).error());
      first = f->value_or(b0);
    }
  }
  if (!first) {  // raw source, or no rollups (yet): the unflushed tail holds every sample
    auto f = first_raw(from, to);
    if (!f) return unexpected(std::move(f).error());
    first = *f;
  }
  if (!first) return h;  // no sample in the span
  const std::int64_t start = *first;
  h.first_utc_ns = start;
  h.step_ns = std::max<std::int64_t>(1, (to - start + max_points - 1) / max_points);

  auto log = activations(sensor_id);
  if (!log) return unexpected(std::move(log).error());
  const ActivationLog act{std::move(*log)};

  const auto n_buckets = static_cast<std::size_t>((to - start + h.step_ns - 1) / h.step_ns);
  std::vector<BucketAcc> buckets(n_buckets);
  std::vector<std::vector<std::int64_t>> cals(n_buckets);
  auto index = [&](std::int64_t t_ns) -> std::optional<std::size_t> {
    const std::int64_t i = (t_ns - start) / h.step_ns;
    if (t_ns < start || i >= static_cast<std::int64_t>(n_buckets)) return std::nullopt;
    return static_cast<std::size_t>(i);
  };
  // Raw samples of [lo, hi) into the buckets; bad quality and non-finite axes are skipped
  // like the rollups skip them. Their calibration is the one stored with each sample.
  auto add_raw = [&](std::int64_t lo, std::int64_t hi) -> SqlStatus {
    return db_.for_each_row(
        "SELECT utc_ns, x_udeg, y_udeg, xt_udeg, yt_udeg, quality, cal FROM samples WHERE "
        "sensor=?1 AND utc_ns >= ?2 AND utc_ns < ?3",
        std::tuple{**key, lo, hi}, "history (raw)", [&](const Stmt& row) {
          if (row.is_null(1) || row.is_null(2)) return;
          if ((static_cast<std::uint32_t>(row.col_int(5)) & kQualityBadMask) != 0) return;
          const auto i = index(row.col_int(0));
          if (!i) return;
          BucketAcc& b = buckets[*i];
          b.x.add(codec::decode_angle(row.col_int(1)));
          b.y.add(codec::decode_angle(row.col_int(2)));
          if (!row.is_null(3) && !row.is_null(4)) {
            b.xt.add(codec::decode_angle(row.col_int(3)));
            b.yt.add(codec::decode_angle(row.col_int(4)));
            add_id(cals[*i], row.is_null(6) ? 0 : row.col_int(6));
          }
        });
  };
  if (h.source == HistorySource::raw) {
    if (auto st = add_raw(start, to); !st) return unexpected(std::move(st).error());
  } else {
    // Buckets overlapping [start, to): one that began before `start` goes to the first point.
    auto rolled = db_.for_each_row(
        kRollupSelect, std::tuple{**key, period, ceil_s(start) - period + 1, ceil_s(to)},
        "history (rollups)", [&](const Stmt& row) {
          const std::int64_t b0 = row.col_int(0) * kNsPerSecond;
          const auto i = index(std::max(b0, start));
          if (!i) return;
          const BucketAcc b = read_bucket(row);
          buckets[*i].merge(b);
          if (b.xt.n > 0) act.over(std::max(b0, start), b0 + period * kNsPerSecond, cals[*i]);
        });
    if (!rolled) return unexpected(std::move(rolled).error());
    // The rollups hold exactly the samples before the sensor's rollup mark (docs/storage.md
    // §3); the later ones wait in the writer's memory for the next rollup flush, so they are
    // read raw here: a history is never behind the committed samples. Without a mark the
    // sensor's rollups are empty and its samples are all in the unflushed tail, which starts
    // at most kLatestTailMarginNs before the newest flushed mark of any sensor.
    auto marks = db_.prepare(
        "SELECT (SELECT upto_utc_ns FROM rollup_marks WHERE sensor=?1), "
        "(SELECT MAX(upto_utc_ns) FROM rollup_marks)",
        false);
    if (!marks) return unexpected(std::move(marks).error());
    marks->bind(1, **key);
    if (marks->step() != SQLITE_ROW) return unexpected(db_.error("history (rollup marks)"));
    std::int64_t tail = start;
    if (!marks->is_null(0)) {
      tail = std::max(start, marks->col_int(0));
    } else if (!marks->is_null(1)) {
      tail = std::max(start, marks->col_int(1) - kLatestTailMarginNs);
    }
    if (tail < to) {
      if (auto s2 = add_raw(tail, to); !s2) return unexpected(std::move(s2).error());
    }
  }
  const std::int64_t step_s = h.step_ns / kNsPerSecond;
  for (std::size_t i = 0; i < buckets.size(); ++i) {
    if (buckets[i].x.n == 0) continue;
    RollupRow r = to_row(buckets[i], sensor_id, step_s, 0);
    r.start_utc_ns = start + static_cast<std::int64_t>(i) * h.step_ns;
    h.points.push_back(std::move(r));
    h.calibration_ids.push_back(std::move(cals[i]));
  }
  return h;
}

}  // namespace plumb::storage
