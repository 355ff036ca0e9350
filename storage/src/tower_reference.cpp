// SPDX-License-Identifier: Apache-2.0
// Towers' reference epochs (docs/conventions.md §5 "Change since a reference epoch",
// docs/storage.md "tower_references"): the writer command that sets one, and the reads of
// references and of stored tower values (nearest an instant, per-level bucket means).
#include <future>
#include <memory>
#include <optional>
#include <string>

#include "plumb/storage/codec.hpp"
#include "plumb/storage/reader.hpp"
#include "plumb/storage/writer.hpp"
#include "writer_db.hpp"

namespace plumb::storage {
namespace {

// The stored tower values of levels 1..n nearest utc_ns, at most tolerance_ns away.
SqlResult<std::optional<TowerReference>> nearest_values(Db& db, const std::string& tower_id,
                                                        std::int64_t utc_ns,
                                                        std::int64_t tolerance_ns) {
  auto nearest = db.first_row(
      "SELECT utc_ns FROM tower_values WHERE tower=?1 AND level>0 AND utc_ns>=?2 AND utc_ns<=?3 "
      "ORDER BY abs(utc_ns - ?4), utc_ns LIMIT 1",
      std::tuple{std::string_view(tower_id), utc_ns - tolerance_ns, utc_ns + tolerance_ns, utc_ns},
      "nearest tower values", [](const Stmt& row) { return row.col_int(0); });
  if (!nearest) return unexpected(std::move(nearest).error());
  if (!*nearest) return std::optional<TowerReference>{};
  TowerReference r;
  r.tower_id = tower_id;
  r.epoch_utc_ns = utc_ns;
  r.values_utc_ns = **nearest;
  auto levels = db.all_rows(
      "SELECT level, xt_udeg, yt_udeg FROM tower_values WHERE tower=?1 AND utc_ns=?2 AND "
      "level>0 AND xt_udeg IS NOT NULL AND yt_udeg IS NOT NULL ORDER BY level",
      std::tuple{std::string_view(tower_id), r.values_utc_ns}, "tower values", [](const Stmt& row) {
        return TowerLevelTilt{static_cast<int>(row.col_int(0)), codec::decode_angle(row.col_int(1)),
                              codec::decode_angle(row.col_int(2))};
      });
  if (!levels) return unexpected(std::move(levels).error());
  if (levels->empty()) return std::optional<TowerReference>{};
  r.levels = std::move(*levels);
  return std::optional<TowerReference>{std::move(r)};
}

SqlStatus insert_reference(Db& db, TowerReference& r) {
  auto inserted = db.exec_bound(
      "INSERT INTO tower_references(tower, epoch_utc_ns, values_utc_ns, set_utc_ns, set_by) "
      "VALUES(?1,?2,?3,?4,?5)",
      std::tuple{std::string_view(r.tower_id), r.epoch_utc_ns, r.values_utc_ns, r.set_utc_ns,
                 std::string_view(r.set_by)},
      "insert tower reference");
  if (!inserted) return inserted;
  r.id = sqlite3_last_insert_rowid(db.get());
  auto lv = db.prepare(
      "INSERT INTO tower_reference_levels(reference, level, xt_udeg, yt_udeg) VALUES(?1,?2,?3,?4)",
      false);
  if (!lv) return unexpected(std::move(lv).error());
  for (const auto& l : r.levels) {
    lv->bind_all(r.id, l.level, codec::encode_angle(l.xt_deg), codec::encode_angle(l.yt_deg));
    if (auto ok = db.run(*lv, "insert tower reference level"); !ok) return ok;
  }
  return {};
}

}  // namespace

std::future<SqlResult<TowerReference>> Writer::set_tower_reference(const std::string& tower_id,
                                                                   std::int64_t epoch_utc_ns,
                                                                   std::int64_t tolerance_ns,
                                                                   const std::string& set_by) {
  return submit_for_value<TowerReference>(
      [=](Impl& db, TowerReference& out) -> SqlStatus {
        auto near = nearest_values(db.db, tower_id, epoch_utc_ns, tolerance_ns);
        if (!near) return unexpected(std::move(near).error());
        if (!*near) {
          return sql_fail(SQLITE_NOTFOUND, "no stored tower values of tower " + tower_id +
                                               " within " +
                                               std::to_string(tolerance_ns / 1'000'000'000) +
                                               " s of " + format_utc_ns(epoch_utc_ns));
        }
        TowerReference r = std::move(**near);
        r.set_utc_ns = plumb::utc_ns();
        r.set_by = set_by;
        if (auto st = insert_reference(db.db, r); !st) return st;
        Event e;
        e.time = plumb::now();
        e.kind = EventKind::tower_reference;
        e.detail = "tower " + tower_id + " reference " + std::to_string(r.id) + " set by " +
                   set_by + ": epoch " + format_utc_ns(r.epoch_utc_ns) + ", stored values of " +
                   format_utc_ns(r.values_utc_ns) + ", " + std::to_string(r.levels.size()) +
                   " levels";
        if (auto st = db.insert(e); !st) return st;
        out = std::move(r);
        return {};
      },
      false);
}

SqlResult<std::vector<TowerReference>> Reader::tower_references(const std::string& tower_id) {
  std::vector<TowerReference> out;
  auto done = db_.for_each_row(
      "SELECT r.id, r.epoch_utc_ns, r.values_utc_ns, r.set_utc_ns, r.set_by, l.level, l.xt_udeg, "
      "l.yt_udeg FROM tower_references r JOIN tower_reference_levels l ON l.reference = r.id "
      "WHERE r.tower=?1 ORDER BY r.id, l.level",
      std::tuple{std::string_view(tower_id)}, "tower references", [&](const Stmt& row) {
        const std::int64_t id = row.col_int(0);
        if (out.empty() || out.back().id != id) {
          TowerReference r;
          r.id = id;
          r.tower_id = tower_id;
          r.epoch_utc_ns = row.col_int(1);
          r.values_utc_ns = row.col_int(2);
          r.set_utc_ns = row.col_int(3);
          r.set_by = row.col_text(4);
          out.push_back(std::move(r));
        }
        out.back().levels.push_back({static_cast<int>(row.col_int(5)),
                                     codec::decode_angle(row.col_int(6)),
                                     codec::decode_angle(row.col_int(7))});
      });
  if (!done) return unexpected(std::move(done).error());
  return out;
}

SqlResult<std::optional<TowerReference>> Reader::tower_reference(const std::string& tower_id) {
  auto all = tower_references(tower_id);
  if (!all) return unexpected(std::move(all).error());
  if (all->empty()) return std::optional<TowerReference>{};
  return std::optional<TowerReference>{std::move(all->back())};
}

SqlResult<std::optional<TowerReference>> Reader::tower_values_near(const std::string& tower_id,
                                                                   std::int64_t utc_ns,
                                                                   std::int64_t tolerance_ns) {
  return nearest_values(db_, tower_id, utc_ns, tolerance_ns);
}

SqlResult<std::vector<TowerBucket>> Reader::tower_buckets(const std::string& tower_id,
                                                          std::int64_t from, std::int64_t to,
                                                          std::int64_t step_ns) {
  std::vector<TowerBucket> out;
  if (step_ns <= 0 || to <= from) return out;
  // Grouped in SQLite: a year of minutes is half a million instants per level.
  auto done = db_.for_each_row(
      "SELECT (utc_ns - ?2) / ?4 AS b, level, COUNT(*), AVG(xt_udeg), AVG(yt_udeg) "
      "FROM tower_values WHERE tower=?1 AND level>0 AND utc_ns>=?2 AND utc_ns<?3 AND "
      "xt_udeg IS NOT NULL AND yt_udeg IS NOT NULL GROUP BY b, level ORDER BY b, level",
      std::tuple{std::string_view(tower_id), from, to, step_ns}, "tower buckets",
      [&](const Stmt& row) {
        const std::int64_t start = from + row.col_int(0) * step_ns;
        if (out.empty() || out.back().start_utc_ns != start) {
          TowerBucket b;
          b.start_utc_ns = start;
          b.count = row.col_int(2);
          out.push_back(std::move(b));
        }
        out.back().levels.push_back({static_cast<int>(row.col_int(1)),
                                     row.col_double(3) / codec::kAngleUnitsPerDeg,
                                     row.col_double(4) / codec::kAngleUnitsPerDeg});
      });
  if (!done) return unexpected(std::move(done).error());
  return out;
}

}  // namespace plumb::storage
