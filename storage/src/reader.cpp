// SPDX-License-Identifier: Apache-2.0
// Read connections: latest sample, events, calibrations, tower values, CSV (history:
// reader_history.cpp; calibration sessions and reprocess jobs: reader_sessions.cpp).
#include "plumb/storage/reader.hpp"

#include <fmt/format.h>

#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>

#include "calibration_row.hpp"
#include "plumb/reading.hpp"
#include "plumb/storage/codec.hpp"
#include "plumb/storage/rollup.hpp"
#include "plumb/storage/schema.hpp"
#include "plumb/time_text.hpp"
#include "reader_common.hpp"
#include "sample_row.hpp"

namespace plumb::storage {

using detail::ceil_s;
using detail::kLatestTailMarginNs;
using detail::kRollupSelect;
using detail::read_bucket;

std::string format_utc_ns(std::int64_t utc_ns) { return format_rfc3339_utc_ms(utc_ns); }

SqlResult<Reader> Reader::open(const std::filesystem::path& db_path, const std::string& vfs) {
  auto db = open_for_reading(db_path, vfs);
  if (!db) return unexpected(std::move(db).error());
  return Reader(std::move(*db));
}

SqlResult<std::optional<std::int64_t>> Reader::sensor_key(const std::string& sensor_id) {
  return db_.first_row("SELECT id FROM sensors WHERE name=?1",
                       std::tuple{std::string_view(sensor_id)}, "select sensor",
                       [](const Stmt& row) { return row.col_int(0); });
}

SqlResult<std::optional<StoredSample>> Reader::latest(const std::string& sensor_id) {
  // Bounded without an index on (sensor, utc_ns) (docs/storage.md §5 "latest"): the newest
  // sample of a sensor is either in the unflushed tail (rows since about the last rollup
  // flush, read backwards), or it is the row at (upto_utc_ns - 1, sensor): a rollup flush
  // moves a sensor's mark to its newest in-order sample + 1, whatever its quality.
  auto key = sensor_key(sensor_id);
  if (!key) return unexpected(std::move(key).error());
  if (!*key) return std::optional<StoredSample>();
  // The newest flushed mark: a mark with its sample at mark - 1 (a sensor's first batch sets
  // its mark to that first sample's own utc_ns, which has no row at mark - 1); one probe per
  // sensor. Its boot tells which boots rows began after the last rollup flush.
  auto marks = db_.prepare(
      "SELECT (SELECT upto_utc_ns FROM rollup_marks WHERE sensor=?1), f.upto, "
      "(SELECT boot FROM samples WHERE utc_ns = f.upto - 1 AND sensor = f.sensor) FROM "
      "(SELECT m.sensor AS sensor, MAX(m.upto_utc_ns) AS upto FROM rollup_marks m WHERE EXISTS "
      "(SELECT 1 FROM samples s WHERE s.utc_ns = m.upto_utc_ns - 1 AND s.sensor = m.sensor)) f",
      false);
  if (!marks) return unexpected(std::move(marks).error());
  marks->bind(1, **key);
  if (marks->step() != SQLITE_ROW) return unexpected(db_.error("latest (marks)"));
  // Every sensor gets a mark with its first committed sample, so no mark means no sample.
  if (marks->is_null(0)) return std::optional<StoredSample>();
  const std::int64_t mark = marks->col_int(0);
  // Nothing flushed yet (a young file): the whole table is the unflushed tail.
  std::int64_t tail_from = std::numeric_limits<std::int64_t>::min();
  if (!marks->is_null(1)) {
    tail_from = marks->col_int(1) - kLatestTailMarginNs;
    if (mark < tail_from) {
      // A sample of this sensor in [mark, tail_from) would be unflushed yet older than the
      // tail: only a wall clock behind the last flush stamps one (a step back, an RTC-less
      // boot), and every such clock starts a boots row after the newest flushed sample's.
      // Then the scan starts at the oldest such clock (docs/storage.md §5).
      auto step = db_.prepare(
          "SELECT MIN(first_utc_ns) FROM boots WHERE first_utc_ns < ?1 AND id > ?2", false);
      if (!step) return unexpected(std::move(step).error());
      step->bind(1, tail_from);
      step->bind(2, marks->is_null(2) ? std::int64_t{0} : marks->col_int(2));
      if (step->step() != SQLITE_ROW) return unexpected(db_.error("latest (boots)"));
      if (!step->is_null(0)) tail_from = std::max(mark, std::min(tail_from, step->col_int(0)));
    }
  }
  const auto sample = [&](const Stmt& row) { return decode_sample_row(row, sensor_id); };
  auto tail =
      db_.first_row(std::string(kSampleSelect) +
                        "WHERE s.utc_ns >= ?2 AND s.sensor=?1 ORDER BY s.utc_ns DESC LIMIT 1",
                    std::tuple{**key, tail_from}, "latest (tail)", sample);
  if (!tail || *tail) return tail;
  if (mark - 1 >= tail_from) return std::optional<StoredSample>();  // the probe was scanned
  // Not in the tail: its newest sample is the one its mark was set from. No row there means
  // retention removed it, and with it every older one (oldest first).
  return db_.first_row(std::string(kSampleSelect) + "WHERE s.utc_ns = ?2 AND s.sensor=?1",
                       std::tuple{**key, mark - 1}, "latest (mark)", sample);
}

SqlResult<std::vector<StoredSample>> Reader::samples(const std::string& sensor_id,
                                                     std::int64_t from, std::int64_t to,
                                                     std::int64_t limit) {
  auto key = sensor_key(sensor_id);
  if (!key) return unexpected(std::move(key).error());
  if (!*key) return std::vector<StoredSample>();
  return db_.all_rows(
      std::string(kSampleSelect) +
          "WHERE s.sensor=?1 AND s.utc_ns >= ?2 AND s.utc_ns < ?3 ORDER BY s.utc_ns LIMIT ?4",
      std::tuple{**key, from, to, limit}, "samples",
      [&](const Stmt& row) { return decode_sample_row(row, sensor_id); });
}

SqlResult<std::vector<RollupRow>> Reader::rollups(const std::string& sensor_id,
                                                  std::int64_t period_s, std::int64_t from,
                                                  std::int64_t to) {
  auto key = sensor_key(sensor_id);
  if (!key) return unexpected(std::move(key).error());
  if (!*key) return std::vector<RollupRow>();
  return db_.all_rows(kRollupSelect, std::tuple{**key, period_s, ceil_s(from), ceil_s(to)},
                      "rollups", [&](const Stmt& row) {
                        return to_row(read_bucket(row), sensor_id, period_s, row.col_int(0));
                      });
}

SqlResult<std::vector<StoredEvent>> Reader::events(std::int64_t from, std::int64_t to,
                                                   std::int64_t limit) {
  return db_.all_rows(
      "SELECT id, utc_ns, mono_ns, kind, sensor, detail FROM events WHERE utc_ns >= ?1 AND utc_ns "
      "< ?2 "
      "ORDER BY utc_ns, id LIMIT ?3",
      std::tuple{from, to, limit}, "events", [](const Stmt& row) {
        StoredEvent e;
        e.id = row.col_int(0);
        e.event.time.utc_ns = row.col_int(1);
        e.event.time.mono_ns = row.col_int(2);
        e.event.kind = event_kind_from_string(row.col_text(3)).value_or(EventKind::storage_note);
        e.event.sensor_id = row.col_text(4);
        e.event.detail = row.col_text(5);
        // Before issue 13 the writer stored the gateway's boot record as power_cycle, with no
        // sensor and the detail "boot ID" (docs/storage.md, "Event kinds").
        if (e.event.kind == EventKind::power_cycle && e.event.sensor_id.empty() &&
            e.event.detail.rfind("boot ", 0) == 0) {
          e.event.kind = EventKind::boot;
        }
        return e;
      });
}

SqlResult<std::vector<Calibration>> Reader::calibrations(const std::string& sensor_id) {
  return db_.all_rows(
      std::string("SELECT ") + detail::kCalibrationColumns +
          " FROM calibrations c JOIN sensors s ON s.id = c.sensor WHERE s.name=?1 ORDER BY c.id",
      std::tuple{std::string_view(sensor_id)}, "calibrations", detail::decode_calibration_row);
}

SqlResult<std::vector<CalibrationActivation>> Reader::activations(const std::string& sensor_id) {
  return db_.all_rows(
      "SELECT a.id, a.calibration, a.activated_by, a.utc_ns, a.reason FROM calibration_activations "
      "a "
      "JOIN sensors s ON s.id = a.sensor WHERE s.name=?1 ORDER BY a.id",
      std::tuple{std::string_view(sensor_id)}, "activations", [&](const Stmt& row) {
        return CalibrationActivation{row.col_int(0),  sensor_id,      row.col_int(1),
                                     row.col_text(2), row.col_int(3), row.col_text(4)};
      });
}

SqlResult<std::int64_t> Reader::active_calibration(const std::string& sensor_id) {
  auto a = activations(sensor_id);
  if (!a) return unexpected(std::move(a).error());
  return a->empty() ? std::int64_t{0} : a->back().calibration_id;
}

SqlResult<std::vector<SensorInfo>> Reader::sensors() {
  return db_.all_rows(
      "SELECT name, config_json, state, updated_utc_ns FROM sensors ORDER BY name", std::tuple{},
      "sensors", [](const Stmt& row) {
        return SensorInfo{row.col_text(0), row.col_text(1), row.col_text(2), row.col_int(3)};
      });
}

SqlResult<std::vector<TowerValue>> Reader::tower_values(const std::string& tower_id,
                                                        std::int64_t from, std::int64_t to) {
  return db_.all_rows(
      "SELECT utc_ns, level, xt_udeg, yt_udeg, dx_t_um, dy_t_um, dn_um, de_um FROM tower_values "
      "WHERE tower=?1 AND utc_ns >= ?2 AND utc_ns < ?3 ORDER BY utc_ns, level",
      std::tuple{std::string_view(tower_id), from, to}, "tower values",
      [&](const Stmt& row) { return decode_tower_value_row(row, tower_id); });
}

SqlStatus Reader::export_csv(const std::string& sensor_id, std::int64_t from, std::int64_t to,
                             std::ostream& out) {
  out << "utc,utc_ns,mono_ns,boot_id,sensor_id,x_deg,y_deg,xt_deg,yt_deg,tilt_deg,lean_azimuth_deg,"
         "temperature_c,quality,calibration_id\n";
  auto key = sensor_key(sensor_id);
  if (!key) return unexpected(std::move(key).error());
  if (!*key) return {};
  auto num = [](double v, int decimals) {
    return std::isfinite(v) ? fmt::format("{:.{}f}", v, decimals) : std::string();
  };
  return db_.for_each_row(
      std::string(kSampleSelect) +
          "WHERE s.sensor=?1 AND s.utc_ns >= ?2 AND s.utc_ns < ?3 ORDER BY s.utc_ns",
      std::tuple{**key, from, to}, "export csv", [&](const Stmt& st) {
        const StoredSample row = decode_sample_row(st, sensor_id);
        const Sample& s = row.sample;
        const auto& c = s.corrected;
        out << format_utc_ns(s.time.utc_ns) << ',' << s.time.utc_ns << ',' << s.time.mono_ns << ','
            << row.boot_id << ',' << sensor_id << ',' << num(s.x_deg, 6) << ',' << num(s.y_deg, 6)
            << ',' << (c ? num(c->xt_deg, 6) : "") << ',' << (c ? num(c->yt_deg, 6) : "") << ','
            << (c ? num(c->tilt_deg, 6) : "") << ',' << (c ? num(c->lean_azimuth_deg, 2) : "")
            << ',' << (s.temperature_c ? num(*s.temperature_c, 2) : "") << ',' << s.quality << ','
            << (c ? std::to_string(c->calibration_id) : "") << '\n';
      });
}

}  // namespace plumb::storage
