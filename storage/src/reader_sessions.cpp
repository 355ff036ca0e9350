// SPDX-License-Identifier: Apache-2.0
// Read connections, the field calibration side: sessions, their marks, files and readings,
// and the reprocess jobs (reader.hpp; docs/storage.md).
#include <fmt/format.h>

#include "plumb/storage/codec.hpp"
#include "plumb/storage/reader.hpp"
#include "plumb/storage/schema.hpp"

namespace plumb::storage {

SqlResult<std::vector<CalibrationSession>> Reader::sessions(const std::string& sensor_id) {
  std::vector<CalibrationSession> out;
  auto st = db_.prepare(
      "SELECT c.id, c.start_utc_ns, c.end_utc_ns, c.label FROM calibration_sessions c JOIN sensors "
      "s "
      "ON s.id = c.sensor WHERE s.name=?1 ORDER BY c.id",
      false);
  if (!st) return unexpected(std::move(st).error());
  st->bind(1, std::string_view(sensor_id));
  int rc;
  while ((rc = st->step()) == SQLITE_ROW) {
    out.push_back({st->col_int(0), sensor_id, st->col_int(1), st->col_int(2), st->col_text(3)});
  }
  if (rc != SQLITE_DONE) return unexpected(db_.error("sessions"));
  return out;
}

namespace {
constexpr const char* kSessionColumns =
    "SELECT c.id, s.name, c.start_utc_ns, c.end_utc_ns, c.label FROM calibration_sessions c "
    "JOIN sensors s ON s.id = c.sensor ";
CalibrationSession session_row(const Stmt& st) {
  return {st.col_int(0), st.col_text(1), st.col_int(2), st.col_int(3), st.col_text(4)};
}
}  // namespace

SqlResult<std::optional<CalibrationSession>> Reader::session(std::int64_t session_id) {
  auto st = db_.prepare(std::string(kSessionColumns) + "WHERE c.id=?1", false);
  if (!st) return unexpected(std::move(st).error());
  st->bind(1, session_id);
  const int rc = st->step();
  if (rc == SQLITE_ROW) return std::optional<CalibrationSession>(session_row(*st));
  if (rc != SQLITE_DONE) return unexpected(db_.error("session"));
  return std::optional<CalibrationSession>();
}

SqlResult<std::vector<CalibrationSession>> Reader::all_sessions() {
  std::vector<CalibrationSession> out;
  auto st = db_.prepare(std::string(kSessionColumns) + "ORDER BY c.id", false);
  if (!st) return unexpected(std::move(st).error());
  int rc;
  while ((rc = st->step()) == SQLITE_ROW) out.push_back(session_row(*st));
  if (rc != SQLITE_DONE) return unexpected(db_.error("sessions"));
  return out;
}

SqlResult<std::vector<SessionMark>> Reader::session_marks(std::int64_t session_id) {
  std::vector<SessionMark> out;
  auto st = db_.prepare("SELECT seq, utc_ns, note FROM session_marks WHERE session=?1 ORDER BY seq",
                        false);
  if (!st) return unexpected(std::move(st).error());
  st->bind(1, session_id);
  int rc;
  while ((rc = st->step()) == SQLITE_ROW)
    out.push_back({session_id, st->col_int(0), st->col_int(1), st->col_text(2)});
  if (rc != SQLITE_DONE) return unexpected(db_.error("session marks"));
  return out;
}

SqlResult<std::vector<SessionFile>> Reader::session_files(std::int64_t session_id,
                                                          bool with_content) {
  std::vector<SessionFile> out;
  auto st = db_.prepare(std::string("SELECT id, name, format, options_json, sha256, ") +
                            (with_content ? "content" : "length(content)") +
                            ", added_by, added_utc_ns, result_json FROM session_files WHERE "
                            "session=?1 ORDER BY id",
                        false);
  if (!st) return unexpected(std::move(st).error());
  st->bind(1, session_id);
  int rc;
  while ((rc = st->step()) == SQLITE_ROW) {
    SessionFile f;
    f.id = st->col_int(0);
    f.session_id = session_id;
    f.name = st->col_text(1);
    f.format = st->col_text(2);
    f.options_json = st->col_text(3);
    f.sha256 = st->col_text(4);
    if (with_content) f.content = st->col_text(5);
    f.added_by = st->col_text(6);
    f.added_utc_ns = st->col_int(7);
    f.result_json = st->col_text(8);
    out.push_back(std::move(f));
  }
  if (rc != SQLITE_DONE) return unexpected(db_.error("session files"));
  return out;
}

SqlResult<std::vector<ReprocessJob>> Reader::reprocess_jobs(const std::string& sensor_id) {
  std::vector<ReprocessJob> out;
  auto st = db_.prepare(
      "SELECT id, sensor, calibration, from_utc_ns, to_utc_ns, next_utc_ns, done_rows, "
      "total_rows, state, started_utc_ns, updated_utc_ns, error FROM reprocess_jobs WHERE "
      "?1 = '' OR sensor = ?1 ORDER BY id",
      false);
  if (!st) return unexpected(std::move(st).error());
  st->bind(1, std::string_view(sensor_id));
  int rc;
  while ((rc = st->step()) == SQLITE_ROW) {
    ReprocessJob j;
    j.id = st->col_int(0);
    j.sensor_id = st->col_text(1);
    j.calibration_id = st->col_int(2);
    j.from_utc_ns = st->col_int(3);
    j.to_utc_ns = st->col_int(4);
    j.next_utc_ns = st->col_int(5);
    j.done_rows = st->col_int(6);
    j.total_rows = st->col_int(7);
    j.state = st->col_text(8);
    j.started_utc_ns = st->col_int(9);
    j.updated_utc_ns = st->col_int(10);
    j.error = st->col_text(11);
    out.push_back(std::move(j));
  }
  if (rc != SQLITE_DONE) return unexpected(db_.error("reprocess jobs"));
  return out;
}

SqlResult<std::vector<SessionReading>> Reader::session_readings(std::int64_t session_id) {
  using namespace codec;
  std::vector<SessionReading> out;
  auto st = db_.prepare(
      "SELECT utc_ns, mono_ns, x_udeg, y_udeg, temp_cc, quality FROM session_readings WHERE "
      "session=?1 "
      "ORDER BY utc_ns",
      false);
  if (!st) return unexpected(std::move(st).error());
  st->bind(1, session_id);
  int rc;
  while ((rc = st->step()) == SQLITE_ROW) {
    SessionReading r;
    r.session_id = session_id;
    r.time.utc_ns = st->col_int(0);
    r.time.mono_ns = st->col_int(1);
    r.x_deg = decode_or_nan(st->col_opt_int(2), kAngleUnitsPerDeg);
    r.y_deg = decode_or_nan(st->col_opt_int(3), kAngleUnitsPerDeg);
    if (!st->is_null(4)) r.temperature_c = decode(st->col_int(4), kTempUnitsPerC);
    r.quality = static_cast<std::uint32_t>(st->col_int(5));
    out.push_back(r);
  }
  if (rc != SQLITE_DONE) return unexpected(db_.error("session readings"));
  return out;
}

}  // namespace plumb::storage
