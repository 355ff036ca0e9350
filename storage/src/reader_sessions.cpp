// SPDX-License-Identifier: Apache-2.0
// Read connections, the field calibration side: sessions, their marks, files and readings,
// and the reprocess jobs (reader.hpp; docs/storage.md).
#include <fmt/format.h>

#include "plumb/storage/codec.hpp"
#include "plumb/storage/reader.hpp"
#include "plumb/storage/schema.hpp"

namespace plumb::storage {

SqlResult<std::vector<CalibrationSession>> Reader::sessions(const std::string& sensor_id) {
  return db_.all_rows(
      "SELECT c.id, c.start_utc_ns, c.end_utc_ns, c.label FROM calibration_sessions c JOIN sensors "
      "s "
      "ON s.id = c.sensor WHERE s.name=?1 ORDER BY c.id",
      std::tuple{std::string_view(sensor_id)}, "sessions", [&](const Stmt& row) {
        return CalibrationSession{row.col_int(0), sensor_id, row.col_int(1), row.col_int(2),
                                  row.col_text(3)};
      });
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
  return db_.first_row(std::string(kSessionColumns) + "WHERE c.id=?1", std::tuple{session_id},
                       "session", session_row);
}

SqlResult<std::vector<CalibrationSession>> Reader::all_sessions() {
  return db_.all_rows(std::string(kSessionColumns) + "ORDER BY c.id", std::tuple{}, "sessions",
                      session_row);
}

SqlResult<std::vector<SessionMark>> Reader::session_marks(std::int64_t session_id) {
  return db_.all_rows(
      "SELECT seq, utc_ns, note FROM session_marks WHERE session=?1 ORDER BY seq",
      std::tuple{session_id}, "session marks", [&](const Stmt& row) {
        return SessionMark{session_id, row.col_int(0), row.col_int(1), row.col_text(2)};
      });
}

SqlResult<std::vector<SessionFile>> Reader::session_files(std::int64_t session_id,
                                                          bool with_content) {
  return db_.all_rows(std::string("SELECT id, name, format, options_json, sha256, ") +
                          (with_content ? "content" : "length(content)") +
                          ", added_by, added_utc_ns, result_json FROM session_files WHERE "
                          "session=?1 ORDER BY id",
                      std::tuple{session_id}, "session files", [&](const Stmt& row) {
                        SessionFile f;
                        f.id = row.col_int(0);
                        f.session_id = session_id;
                        f.name = row.col_text(1);
                        f.format = row.col_text(2);
                        f.options_json = row.col_text(3);
                        f.sha256 = row.col_text(4);
                        if (with_content) f.content = row.col_text(5);
                        f.added_by = row.col_text(6);
                        f.added_utc_ns = row.col_int(7);
                        f.result_json = row.col_text(8);
                        return f;
                      });
}

SqlResult<std::vector<ReprocessJob>> Reader::reprocess_jobs(const std::string& sensor_id) {
  return db_.all_rows(
      "SELECT id, sensor, calibration, from_utc_ns, to_utc_ns, next_utc_ns, done_rows, "
      "total_rows, state, started_utc_ns, updated_utc_ns, error FROM reprocess_jobs WHERE "
      "?1 = '' OR sensor = ?1 ORDER BY id",
      std::tuple{std::string_view(sensor_id)}, "reprocess jobs", [](const Stmt& row) {
        ReprocessJob j;
        j.id = row.col_int(0);
        j.sensor_id = row.col_text(1);
        j.calibration_id = row.col_int(2);
        j.from_utc_ns = row.col_int(3);
        j.to_utc_ns = row.col_int(4);
        j.next_utc_ns = row.col_int(5);
        j.done_rows = row.col_int(6);
        j.total_rows = row.col_int(7);
        j.state = row.col_text(8);
        j.started_utc_ns = row.col_int(9);
        j.updated_utc_ns = row.col_int(10);
        j.error = row.col_text(11);
        return j;
      });
}

SqlResult<std::vector<SessionReading>> Reader::session_readings(std::int64_t session_id) {
  using namespace codec;
  return db_.all_rows(
      "SELECT utc_ns, mono_ns, x_udeg, y_udeg, temp_cc, quality FROM session_readings WHERE "
      "session=?1 "
      "ORDER BY utc_ns",
      std::tuple{session_id}, "session readings", [&](const Stmt& row) {
        SessionReading r;
        r.session_id = session_id;
        r.time.utc_ns = row.col_int(0);
        r.time.mono_ns = row.col_int(1);
        r.x_deg = decode_or_nan(row.col_opt_int(2), kAngleUnitsPerDeg);
        r.y_deg = decode_or_nan(row.col_opt_int(3), kAngleUnitsPerDeg);
        if (!row.is_null(4)) r.temperature_c = decode(row.col_int(4), kTempUnitsPerC);
        r.quality = static_cast<std::uint32_t>(row.col_int(5));
        return r;
      });
}

}  // namespace plumb::storage
