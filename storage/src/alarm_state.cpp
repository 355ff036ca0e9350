// SPDX-License-Identifier: Apache-2.0
// Alarm states (docs/storage.md "alarm_states", docs/alarms.md "Restart"): the writer
// command that stores a state with its event in one transaction, and the read at start.
#include <future>
#include <memory>
#include <optional>
#include <string>

#include "plumb/storage/reader.hpp"
#include "plumb/storage/writer.hpp"
#include "writer_db.hpp"

namespace plumb::storage {
namespace {

SqlStatus upsert_state(Db& db, const AlarmStateRow& r) {
  return db.exec_bound(
      "INSERT OR REPLACE INTO alarm_states(id, kind, severity, acknowledged, acknowledged_by, "
      "reason, value, limit_value, unit, since_utc_ns, updated_utc_ns) "
      "VALUES(?1,?2,?3,?4,?5,?6,?7,?8,?9,?10,?11)",
      std::tuple{std::string_view(r.id), std::string_view(r.kind), std::string_view(r.severity),
                 r.acknowledged ? 1 : 0, std::string_view(r.acknowledged_by),
                 std::string_view(r.reason), r.value, r.limit, std::string_view(r.unit),
                 r.since_utc_ns, r.updated_utc_ns},
      "store alarm state");
}

}  // namespace

std::future<SqlStatus> Writer::save_alarm_state(AlarmStateRow row,
                                                const std::optional<Event>& event) {
  // On failure (a fault, or the writer stopping before it ran) the event goes on as an
  // ordinary one: it is buffered and retried like every event, so it is not lost.
  auto then = [this, event](const SqlStatus& st) {
    if (!st && event) (void)enqueue(*event);
  };
  return submit(
      [row = std::move(row), event](Impl& db) -> SqlStatus {
        if (auto st = upsert_state(db.db, row); !st) return st;
        if (event) return db.insert(*event);
        return {};
      },
      false, std::move(then));
}

SqlResult<std::vector<AlarmStateRow>> Reader::alarm_states() {
  // A database no writer has opened since alarms came (the table is made at open) has none.
  auto has = db_.first_row("SELECT 1 FROM sqlite_master WHERE type='table' AND name='alarm_states'",
                           std::tuple{}, "alarm states", [](const Stmt&) { return true; });
  if (!has) return unexpected(std::move(has).error());
  if (!*has) return std::vector<AlarmStateRow>();
  return db_.all_rows(
      "SELECT id, kind, severity, acknowledged, acknowledged_by, reason, value, limit_value, "
      "unit, since_utc_ns, updated_utc_ns FROM alarm_states ORDER BY id",
      std::tuple{}, "alarm states", [](const Stmt& row) {
        AlarmStateRow r;
        r.id = row.col_text(0);
        r.kind = row.col_text(1);
        r.severity = row.col_text(2);
        r.acknowledged = row.col_int(3) != 0;
        r.acknowledged_by = row.col_text(4);
        r.reason = row.col_text(5);
        if (!row.is_null(6)) r.value = row.col_double(6);
        r.limit = row.col_double(7);
        r.unit = row.col_text(8);
        r.since_utc_ns = row.col_int(9);
        r.updated_utc_ns = row.col_int(10);
        return r;
      });
}

}  // namespace plumb::storage
