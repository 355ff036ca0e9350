// SPDX-License-Identifier: Apache-2.0
// Writer commands: calibrations (add, activate, rollback), sessions, re-correction, pruning.
#include <functional>
#include <future>
#include <memory>

#include "plumb/storage/rollback.hpp"
#include "plumb/storage/writer.hpp"
#include "writer_db.hpp"

namespace plumb::storage {
namespace {

std::string calibration_event_detail(const std::string& what, std::int64_t id,
                                     const std::string& who, const std::string& reason) {
  return what + " calibration " + std::to_string(id) + " by " + who +
         (reason.empty() ? std::string() : ": " + reason);
}

SqlStatus insert_event(Writer::Impl& db, EventKind kind, const std::string& sensor,
                       std::string detail) {
  Event e;
  e.time = plumb::now();
  e.kind = kind;
  e.sensor_id = sensor;
  e.detail = std::move(detail);
  return db.insert(e);
}

}  // namespace

std::future<SqlResult<std::int64_t>> Writer::add_calibration(Calibration c, bool activate,
                                                             std::string reason) {
  return submit_for_value<std::int64_t>(
      [c = std::move(c), activate, reason = std::move(reason)](Impl& db,
                                                               std::int64_t& id) -> SqlStatus {
        auto r = db.add_calibration(c);
        if (!r) return unexpected(std::move(r).error());
        id = *r;
        auto e = insert_event(db, EventKind::calibration_change, c.sensor_id,
                              calibration_event_detail("added", *r, c.applied_by, reason));
        if (!e) return e;
        if (!activate) return {};
        auto key = db.sensor_key(c.sensor_id);
        if (!key) return unexpected(std::move(key).error());
        if (auto st = db.activate(*key, *r, c.applied_by, reason, plumb::utc_ns()); !st) return st;
        return insert_event(db, EventKind::calibration_change, c.sensor_id,
                            calibration_event_detail("activated", *r, c.applied_by, reason));
      },
      true);
}

std::future<SqlStatus> Writer::activate_calibration(const std::string& sensor_id,
                                                    std::int64_t calibration_id,
                                                    const std::string& who,
                                                    const std::string& reason) {
  return submit(
      [=](Impl& db) -> SqlStatus {
        auto key = db.sensor_key(sensor_id);
        if (!key) return unexpected(std::move(key).error());
        if (auto st = db.activate(*key, calibration_id, who, reason, plumb::utc_ns()); !st)
          return st;
        return insert_event(db, EventKind::calibration_change, sensor_id,
                            calibration_event_detail("activated", calibration_id, who, reason));
      },
      true);
}

std::future<SqlResult<std::int64_t>> Writer::rollback_calibration(const std::string& sensor_id,
                                                                  const std::string& who,
                                                                  std::optional<std::int64_t> to) {
  return submit_for_value<std::int64_t>(
      [=](Impl& db, std::int64_t& id) -> SqlStatus {
        auto key = db.sensor_key(sensor_id);
        if (!key) return unexpected(std::move(key).error());
        // The sensor's activations, oldest first, replayed as its undo stack (rollback.hpp).
        auto st = db.db.prepare(
            "SELECT calibration, reason FROM calibration_activations WHERE sensor=?1 ORDER BY id",
            false);
        if (!st) return unexpected(std::move(st).error());
        st->bind(1, *key);
        std::vector<CalibrationActivation> rows;
        while (st->step() == SQLITE_ROW) {
          CalibrationActivation a;
          a.calibration_id = st->col_int(0);
          a.reason = st->col_text(1);
          rows.push_back(std::move(a));
        }
        if (to && *to != 0) {
          auto own = db.db.prepare("SELECT 1 FROM calibrations WHERE id=?1 AND sensor=?2", false);
          if (!own) return unexpected(std::move(own).error());
          own->bind(1, *to);
          own->bind(2, *key);
          if (own->step() != SQLITE_ROW) {
            return sql_fail(SQLITE_NOTFOUND, "sensor " + sensor_id + " has no calibration " +
                                                 std::to_string(*to) +
                                                 " (plumbctl calib history lists them)");
          }
        }
        auto plan = plan_rollback(rows, to);
        if (!plan)
          return sql_fail(SQLITE_NOTFOUND, "sensor " + sensor_id + ": " + plan.error().message);
        id = plan->target_id;
        if (auto a = db.activate(*key, plan->target_id, who, plan->reason, plumb::utc_ns()); !a)
          return a;
        return insert_event(db, EventKind::calibration_change, sensor_id,
                            calibration_event_detail("rolled back to", plan->target_id, who, {}));
      },
      true);
}

std::future<SqlResult<std::int64_t>> Writer::open_session(const std::string& sensor_id,
                                                          const std::string& label,
                                                          std::int64_t start_utc_ns) {
  return submit_for_value<std::int64_t>(
      [=](Impl& db, std::int64_t& id) -> SqlStatus {
        auto key = db.sensor_key(sensor_id);
        if (!key) return unexpected(std::move(key).error());
        // One open session per sensor: its readings are copied to exactly one session.
        if (auto o = db.open_sessions.find(*key); o != db.open_sessions.end()) {
          return sql_fail(SQLITE_CONSTRAINT, "sensor " + sensor_id + " already has session " +
                                                 std::to_string(o->second.first) +
                                                 " open; stop it first");
        }
        auto opened = db.db.exec_bound(
            "INSERT INTO calibration_sessions(sensor, start_utc_ns, label) VALUES(?1,?2,?3)",
            std::tuple{*key, start_utc_ns, std::string_view(label)}, "open session");
        if (!opened) return opened;
        id = sqlite3_last_insert_rowid(db.db.get());
        // Samples of the window already stored (a session may start in the past).
        auto copied = db.db.exec_bound(
            "INSERT OR IGNORE INTO session_readings(session, utc_ns, mono_ns, x_udeg, y_udeg, "
            "temp_cc, quality) SELECT ?1, s.utc_ns, s.utc_ns - b.utc_minus_mono_ns - s.mono_d_ns, "
            "s.x_udeg, s.y_udeg, s.temp_cc, s.quality FROM samples s JOIN boots b ON b.id = s.boot "
            "WHERE s.sensor=?2 AND s.utc_ns >= ?3",
            std::tuple{id, *key, start_utc_ns}, "copy session readings");
        if (!copied) return copied;
        db.open_sessions[*key] = {id, start_utc_ns};
        return {};
      },
      false);
}

std::future<SqlStatus> Writer::close_session(std::int64_t session_id, std::int64_t end_utc_ns) {
  return submit(
      [=](Impl& db) -> SqlStatus {
        auto closed = db.db.exec_bound(
            "UPDATE calibration_sessions SET end_utc_ns=?2 WHERE id=?1 AND end_utc_ns=0",
            std::tuple{session_id, end_utc_ns}, "close session");
        if (!closed) return closed;
        if (sqlite3_changes(db.db.get()) == 0) {
          return sql_fail(SQLITE_NOTFOUND, "no open session " + std::to_string(session_id) +
                                               " (unknown or stopped)");
        }
        // Readings copied while the close was queued behind later samples.
        auto trimmed =
            db.db.exec_bound("DELETE FROM session_readings WHERE session=?1 AND utc_ns >= ?2",
                             std::tuple{session_id, end_utc_ns}, "trim session readings");
        if (!trimmed) return trimmed;
        return db.load_open_sessions();
      },
      false);
}

std::future<SqlResult<std::int64_t>> Writer::mark_session(std::int64_t session_id,
                                                          std::int64_t utc_ns,
                                                          const std::string& note) {
  return submit_for_value<std::int64_t>(
      [=](Impl& db, std::int64_t& seq) -> SqlStatus {
        auto open = db.db.prepare("SELECT end_utc_ns FROM calibration_sessions WHERE id=?1", false);
        if (!open) return unexpected(std::move(open).error());
        open->bind(1, session_id);
        if (open->step() != SQLITE_ROW)
          return sql_fail(SQLITE_NOTFOUND, "no session " + std::to_string(session_id));
        if (open->col_int(0) != 0)
          return sql_fail(SQLITE_NOTFOUND, "session " + std::to_string(session_id) + " is stopped");
        auto next = db.db.prepare(
            "SELECT COALESCE(MAX(seq), 0) + 1 FROM session_marks WHERE session=?1", false);
        if (!next) return unexpected(std::move(next).error());
        next->bind(1, session_id);
        if (next->step() != SQLITE_ROW) return unexpected(db.db.error("next mark"));
        seq = next->col_int(0);
        return db.db.exec_bound(
            "INSERT INTO session_marks(session, seq, utc_ns, note) VALUES(?1,?2,?3,?4)",
            std::tuple{session_id, seq, utc_ns, std::string_view(note)}, "mark session");
      },
      false);
}

std::future<SqlResult<std::int64_t>> Writer::add_session_file(SessionFile file) {
  return submit_for_value<std::int64_t>(
      [file = std::move(file)](Impl& db, std::int64_t& id) -> SqlStatus {
        auto added = db.db.exec_bound(
            "INSERT INTO session_files(session, name, format, options_json, sha256, content, "
            "added_by, added_utc_ns, result_json) VALUES(?1,?2,?3,?4,?5,?6,?7,?8,?9)",
            std::tuple{file.session_id, std::string_view(file.name), std::string_view(file.format),
                       std::string_view(file.options_json), std::string_view(file.sha256),
                       Blob{file.content}, std::string_view(file.added_by), file.added_utc_ns,
                       std::string_view(file.result_json)},
            "add session file");
        if (!added) return added;
        id = sqlite3_last_insert_rowid(db.db.get());
        return {};
      },
      false);
}

namespace {
SqlStatus write_job(Writer::Impl& db, const ReprocessJob& j, std::int64_t* id) {
  auto st = db.db.prepare(
      j.id == 0 ? "INSERT INTO reprocess_jobs(sensor, calibration, from_utc_ns, to_utc_ns, "
                  "next_utc_ns, done_rows, total_rows, state, started_utc_ns, updated_utc_ns, "
                  "error) VALUES(?2,?3,?4,?5,?6,?7,?8,?9,?10,?11,?12)"
                : "INSERT OR REPLACE INTO reprocess_jobs(id, sensor, calibration, from_utc_ns, "
                  "to_utc_ns, next_utc_ns, done_rows, total_rows, state, started_utc_ns, "
                  "updated_utc_ns, error) VALUES(?1,?2,?3,?4,?5,?6,?7,?8,?9,?10,?11,?12)",
      false);
  if (!st) return unexpected(std::move(st).error());
  if (j.id != 0) st->bind(1, j.id);
  st->bind(2, std::string_view(j.sensor_id));
  st->bind(3, j.calibration_id);
  st->bind(4, j.from_utc_ns);
  st->bind(5, j.to_utc_ns);
  st->bind(6, j.next_utc_ns);
  st->bind(7, j.done_rows);
  st->bind(8, j.total_rows);
  st->bind(9, std::string_view(j.state));
  st->bind(10, j.started_utc_ns);
  st->bind(11, j.updated_utc_ns);
  st->bind(12, std::string_view(j.error));
  if (auto r = db.db.run(*st, "save reprocess job"); !r) return r;
  if (id != nullptr) *id = j.id != 0 ? j.id : sqlite3_last_insert_rowid(db.db.get());
  return {};
}
}  // namespace

std::future<SqlResult<std::int64_t>> Writer::save_reprocess_job(ReprocessJob job) {
  return submit_for_value<std::int64_t>(
      [job = std::move(job)](Impl& db, std::int64_t& id) -> SqlStatus {
        return write_job(db, job, &id);
      },
      false);
}

std::future<SqlStatus> Writer::reprocess_chunk(ReprocessJob progress,
                                               std::vector<Recorrection> updates) {
  return submit(
      [progress = std::move(progress), updates = std::move(updates)](Impl& db) -> SqlStatus {
        if (!updates.empty()) {
          auto key = db.sensor_key(progress.sensor_id);
          if (!key) return unexpected(std::move(key).error());
          if (auto st = db.recorrect(*key, updates); !st) return st;
        }
        return write_job(db, progress, nullptr);
      },
      false);
}

std::future<SqlStatus> Writer::recorrect(std::string sensor_id, std::vector<Recorrection> updates) {
  return submit(
      [sensor_id = std::move(sensor_id), updates = std::move(updates)](Impl& db) -> SqlStatus {
        auto key = db.sensor_key(sensor_id);
        if (!key) return unexpected(std::move(key).error());
        if (auto st = db.recorrect(*key, updates); !st) return st;
        return insert_event(db, EventKind::calibration_change, sensor_id,
                            "re-corrected " + std::to_string(updates.size()) + " samples");
      },
      false);
}

std::future<SqlStatus> Writer::prune_now() {
  const RetentionOptions r = options_.retention;
  const auto now_fn = options_.now_utc_ns;
  auto* pruned = &pruned_;
  return submit(
      [r, now_fn, pruned](Impl& db) -> SqlStatus {
        auto n = db.prune_step(r, now_fn());
        if (!n) return unexpected(std::move(n).error());
        pruned->fetch_add(static_cast<std::uint64_t>(*n));
        return {};
      },
      false);
}

}  // namespace plumb::storage
