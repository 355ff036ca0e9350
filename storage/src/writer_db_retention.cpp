// SPDX-License-Identifier: Apache-2.0
// The writer's retention step (writer_db.hpp, prune_step; docs/storage.md §3 "Retention"
// and §4 "WAL budget"): raw samples, rollups and events past their age, the oldest rows when
// the volume is short of space, and the oldest sensor's rows over the size bound.
#include <algorithm>
#include <limits>
#include <optional>
#include <vector>

#include "writer_db.hpp"

namespace plumb::storage {

SqlResult<std::int64_t> Writer::Impl::prune_step(const RetentionOptions& r, std::int64_t now_utc_ns,
                                                 std::int64_t volume_rows) {
  std::int64_t deleted = 0;
  std::vector<std::int64_t> sensors;
  {
    auto st = db.prepare("SELECT id FROM sensors", false);
    if (!st) return unexpected(std::move(st).error());
    while (st->step() == SQLITE_ROW) sensors.push_back(st->col_int(0));
  }
  // Delete at most n rows of one sensor older than cutoff, oldest first, via the primary key.
  auto del_samples = db.prepare(
      "DELETE FROM samples WHERE sensor=?1 AND utc_ns < ?2 AND utc_ns <= COALESCE((SELECT utc_ns "
      "FROM samples WHERE sensor=?1 AND utc_ns < ?2 ORDER BY utc_ns LIMIT 1 OFFSET ?3), ?2)",
      false);
  if (!del_samples) return unexpected(std::move(del_samples).error());
  auto del_rollups = db.prepare(
      "DELETE FROM rollups WHERE sensor=?1 AND period_s=?4 AND bucket_s < ?2 AND bucket_s <= "
      "COALESCE((SELECT bucket_s FROM rollups WHERE sensor=?1 AND period_s=?4 AND bucket_s < ?2 "
      "ORDER BY bucket_s LIMIT 1 OFFSET ?3), ?2)",
      false);
  if (!del_rollups) return unexpected(std::move(del_rollups).error());
  const std::int64_t step = std::max(1, r.prune_rows_per_step) - 1;
  auto run_delete = [&](Stmt& st, std::int64_t sensor, std::int64_t cutoff,
                        std::int64_t period) -> SqlStatus {
    st.reset();
    st.bind(1, sensor);
    st.bind(2, cutoff);
    st.bind(3, step);
    if (period != 0) st.bind(4, period);
    if (auto e = db.run(st, "prune"); !e) return e;
    deleted += sqlite3_changes(db.get());
    return {};
  };
  // The per-sensor deletes read the time-ordered key from the oldest row, skipping the other
  // sensors' rows: without a bound, a sensor with fewer than prune_rows_per_step rows due
  // (a silent one) would read every due row, or the whole table under the size bound. So
  // each step reads at most the oldest prune_rows_per_step x sensors rows (docs/storage.md
  // §3 "Retention"), computed only when something is due.
  std::optional<std::int64_t> window_end;
  auto window = [&]() -> SqlResult<std::int64_t> {
    if (window_end) return *window_end;
    auto st = db.prepare("SELECT utc_ns FROM samples ORDER BY utc_ns LIMIT 1 OFFSET ?1", false);
    if (!st) return unexpected(std::move(st).error());
    st->bind(1, std::max<std::int64_t>(1, r.prune_rows_per_step) *
                    std::max<std::int64_t>(1, static_cast<std::int64_t>(sensors.size())));
    const int rc = st->step();
    if (rc == SQLITE_ROW) {
      window_end = st->col_int(0) + 1;
    } else if (rc == SQLITE_DONE) {
      window_end = std::numeric_limits<std::int64_t>::max();
    } else {
      return unexpected(db.error("prune window"));
    }
    return *window_end;
  };
  std::optional<std::int64_t> oldest_raw;
  {
    auto st = db.prepare("SELECT utc_ns FROM samples ORDER BY utc_ns LIMIT 1", false);
    if (!st) return unexpected(std::move(st).error());
    if (st->step() == SQLITE_ROW) oldest_raw = st->col_int(0);
  }
  const std::int64_t raw_cutoff = now_utc_ns - r.raw_keep_s * 1'000'000'000;
  for (const auto sensor : sensors) {
    if (r.raw_keep_s > 0 && oldest_raw && *oldest_raw < raw_cutoff) {
      auto end = window();
      if (!end) return unexpected(std::move(end).error());
      if (auto e = run_delete(*del_samples, sensor, std::min(raw_cutoff, *end), 0); !e)
        return unexpected(std::move(e).error());
    }
    if (r.minute_keep_s > 0) {
      if (auto e = run_delete(*del_rollups, sensor, now_utc_ns / 1'000'000'000 - r.minute_keep_s,
                              kMinuteS);
          !e)
        return unexpected(std::move(e).error());
    }
    if (r.hour_keep_s > 0) {
      if (auto e =
              run_delete(*del_rollups, sensor, now_utc_ns / 1'000'000'000 - r.hour_keep_s, kHourS);
          !e)
        return unexpected(std::move(e).error());
    }
  }
  if (r.events_keep_s > 0) {
    auto e = db.exec_bound(
        "DELETE FROM events WHERE id IN (SELECT id FROM events WHERE utc_ns < ?1 "
        "ORDER BY utc_ns LIMIT ?2)",
        std::tuple{now_utc_ns - r.events_keep_s * 1'000'000'000, r.prune_rows_per_step},
        "prune events");
    if (!e) return unexpected(std::move(e).error());
    deleted += sqlite3_changes(db.get());
  }
  if (volume_rows > 0) {
    // Short of space on the volume: the oldest rows of all sensors. Samples are clustered by
    // time (schema v2), so these rows fill whole leaf pages, which go to the free list and
    // are reused by the next commits; deleting one sensor's rows would free hardly a page.
    auto e = db.exec_bound(
        "DELETE FROM samples WHERE utc_ns < COALESCE((SELECT utc_ns FROM samples ORDER BY "
        "utc_ns LIMIT 1 OFFSET ?1), (SELECT MAX(utc_ns) FROM samples))",
        std::tuple{volume_rows}, "prune for the volume");
    if (!e) return unexpected(std::move(e).error());
    deleted += sqlite3_changes(db.get());
  }
  if (r.max_db_bytes > 0) {
    auto pages = db.query_int("PRAGMA page_count");
    auto free_pages = db.query_int("PRAGMA freelist_count");
    auto page_size = db.query_int("PRAGMA page_size");
    if (!pages || !free_pages || !page_size) return sql_fail(SQLITE_IOERR, "size query failed");
    if ((*pages - *free_pages) * *page_size > r.max_db_bytes) {
      // Over the size bound: the sensor with the oldest raw sample loses its oldest rows.
      // Samples are clustered by time (schema v2): the first row is the oldest.
      auto st = db.prepare("SELECT sensor FROM samples ORDER BY utc_ns LIMIT 1", false);
      if (!st) return unexpected(std::move(st).error());
      if (st->step() == SQLITE_ROW) {
        const std::int64_t sensor = st->col_int(0);
        auto end = window();
        if (!end) return unexpected(std::move(end).error());
        if (auto e = run_delete(*del_samples, sensor, *end, 0); !e)
          return unexpected(std::move(e).error());
      }
    }
  }
  return deleted;
}

}  // namespace plumb::storage
