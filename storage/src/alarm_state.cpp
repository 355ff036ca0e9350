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
  auto st = db.prepare(
      "INSERT OR REPLACE INTO alarm_states(id, kind, severity, acknowledged, acknowledged_by, "
      "reason, value, limit_value, unit, since_utc_ns, updated_utc_ns) "
      "VALUES(?1,?2,?3,?4,?5,?6,?7,?8,?9,?10,?11)",
      false);
  if (!st) return unexpected(std::move(st).error());
  st->bind(1, std::string_view(r.id));
  st->bind(2, std::string_view(r.kind));
  st->bind(3, std::string_view(r.severity));
  st->bind(4, r.acknowledged ? 1 : 0);
  st->bind(5, std::string_view(r.acknowledged_by));
  st->bind(6, std::string_view(r.reason));
  if (r.value) {
    st->bind(7, *r.value);
  } else {
    st->bind_null(7);
  }
  st->bind(8, r.limit);
  st->bind(9, std::string_view(r.unit));
  st->bind(10, r.since_utc_ns);
  st->bind(11, r.updated_utc_ns);
  return db.run(*st, "store alarm state");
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
  std::vector<AlarmStateRow> out;
  // A database no writer has opened since alarms came (the table is made at open) has none.
  auto has =
      db_.prepare("SELECT 1 FROM sqlite_master WHERE type='table' AND name='alarm_states'", false);
  if (!has) return unexpected(std::move(has).error());
  const int hrc = has->step();
  if (hrc == SQLITE_DONE) return out;
  if (hrc != SQLITE_ROW) return unexpected(db_.error("alarm states"));
  auto st = db_.prepare(
      "SELECT id, kind, severity, acknowledged, acknowledged_by, reason, value, limit_value, "
      "unit, since_utc_ns, updated_utc_ns FROM alarm_states ORDER BY id",
      false);
  if (!st) return unexpected(std::move(st).error());
  int rc;
  while ((rc = st->step()) == SQLITE_ROW) {
    AlarmStateRow r;
    r.id = st->col_text(0);
    r.kind = st->col_text(1);
    r.severity = st->col_text(2);
    r.acknowledged = st->col_int(3) != 0;
    r.acknowledged_by = st->col_text(4);
    r.reason = st->col_text(5);
    if (!st->is_null(6)) r.value = st->col_double(6);
    r.limit = st->col_double(7);
    r.unit = st->col_text(8);
    r.since_utc_ns = st->col_int(9);
    r.updated_utc_ns = st->col_int(10);
    out.push_back(std::move(r));
  }
  if (rc != SQLITE_DONE) return unexpected(db_.error("alarm states"));
  return out;
}

}  // namespace plumb::storage
