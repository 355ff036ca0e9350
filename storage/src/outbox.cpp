// SPDX-License-Identifier: Apache-2.0
// The uplink's outbox reads (outbox.hpp) and the writer's cursor upsert (uplink_cursors).
#include "plumb/storage/outbox.hpp"

#include <map>

#include "plumb/storage/codec.hpp"
#include "sample_row.hpp"
#include "writer_db.hpp"

namespace plumb::storage {
namespace {

SqlResult<std::map<std::int64_t, std::string>> sensor_names(Db& db) {
  std::map<std::int64_t, std::string> out;
  auto st = db.prepare("SELECT id, name FROM sensors", false);
  if (!st) return unexpected(std::move(st).error());
  int rc;
  while ((rc = st->step()) == SQLITE_ROW) out.emplace(st->col_int(0), st->col_text(1));
  if (rc != SQLITE_DONE) return unexpected(db.error("sensor names"));
  return out;
}

SqlResult<std::optional<OutboxKey>> one_key(Db& db, const char* sql, const std::string* bind1,
                                            const char* what) {
  auto st = db.prepare(sql, false);
  if (!st) return unexpected(std::move(st).error());
  if (bind1 != nullptr) st->bind(1, std::string_view(*bind1));
  const int rc = st->step();
  if (rc == SQLITE_ROW) return std::optional<OutboxKey>(OutboxKey{st->col_int(0), st->col_int(1)});
  if (rc == SQLITE_DONE) return std::optional<OutboxKey>();
  return unexpected(db.error(what));
}

}  // namespace

SqlResult<std::vector<KeyedSample>> samples_after(Reader& r, OutboxKey after, OutboxKey until,
                                                  std::int64_t limit) {
  std::vector<KeyedSample> out;
  auto names = sensor_names(r.db());
  if (!names) return unexpected(std::move(names).error());
  // The primary key is (utc_ns, sensor): a range of it, read in key order.
  auto st = r.db().prepare(
      std::string(kSampleSelect) +
          "WHERE (s.utc_ns, s.sensor) > (?1, ?2) AND (s.utc_ns, s.sensor) <= (?3, ?4) "
          "ORDER BY s.utc_ns, s.sensor LIMIT ?5",
      false);
  if (!st) return unexpected(std::move(st).error());
  st->bind(1, after.utc_ns);
  st->bind(2, after.sub);
  st->bind(3, until.utc_ns);
  st->bind(4, until.sub);
  st->bind(5, limit);
  int rc;
  while ((rc = st->step()) == SQLITE_ROW) {
    const std::int64_t sensor = st->col_int(13);
    const auto it = names->find(sensor);
    KeyedSample k;
    k.key = {st->col_int(0), sensor};
    k.stored = decode_sample_row(*st, it != names->end() ? it->second : std::to_string(sensor));
    out.push_back(std::move(k));
  }
  if (rc != SQLITE_DONE) return unexpected(r.db().error("samples after key"));
  return out;
}

SqlResult<std::optional<OutboxKey>> newest_sample_key(Reader& r) {
  return one_key(r.db(),
                 "SELECT utc_ns, sensor FROM samples ORDER BY utc_ns DESC, sensor DESC "
                 "LIMIT 1",
                 nullptr, "newest sample");
}

SqlResult<std::optional<OutboxKey>> oldest_sample_key(Reader& r) {
  return one_key(r.db(), "SELECT utc_ns, sensor FROM samples ORDER BY utc_ns, sensor LIMIT 1",
                 nullptr, "oldest sample");
}

SqlResult<std::vector<KeyedTowerValue>> tower_values_after(Reader& r, const std::string& tower,
                                                           OutboxKey after, OutboxKey until,
                                                           std::int64_t limit) {
  using namespace codec;
  std::vector<KeyedTowerValue> out;
  auto st = r.db().prepare(
      "SELECT utc_ns, level, xt_udeg, yt_udeg, dx_t_um, dy_t_um, dn_um, de_um FROM tower_values "
      "WHERE tower = ?1 AND (utc_ns, level) > (?2, ?3) AND (utc_ns, level) <= (?4, ?5) "
      "ORDER BY utc_ns, level LIMIT ?6",
      false);
  if (!st) return unexpected(std::move(st).error());
  st->bind(1, std::string_view(tower));
  st->bind(2, after.utc_ns);
  st->bind(3, after.sub);
  st->bind(4, until.utc_ns);
  st->bind(5, until.sub);
  st->bind(6, limit);
  int rc;
  while ((rc = st->step()) == SQLITE_ROW) {
    KeyedTowerValue k;
    k.key = {st->col_int(0), st->col_int(1)};
    TowerValue& v = k.value;
    v.tower_id = tower;
    v.utc_ns = st->col_int(0);
    v.level = static_cast<int>(st->col_int(1));
    v.xt_deg = decode_or_nan(st->col_opt_int(2), kAngleUnitsPerDeg);
    v.yt_deg = decode_or_nan(st->col_opt_int(3), kAngleUnitsPerDeg);
    v.dx_t_m = decode_or_nan(st->col_opt_int(4), kLengthUnitsPerM);
    v.dy_t_m = decode_or_nan(st->col_opt_int(5), kLengthUnitsPerM);
    v.dn_m = decode_or_nan(st->col_opt_int(6), kLengthUnitsPerM);
    v.de_m = decode_or_nan(st->col_opt_int(7), kLengthUnitsPerM);
    out.push_back(std::move(k));
  }
  if (rc != SQLITE_DONE) return unexpected(r.db().error("tower values after key"));
  return out;
}

SqlResult<std::optional<OutboxKey>> newest_tower_key(Reader& r, const std::string& tower) {
  return one_key(r.db(),
                 "SELECT utc_ns, level FROM tower_values WHERE tower = ?1 ORDER BY "
                 "utc_ns DESC, level DESC LIMIT 1",
                 &tower, "newest tower value");
}

SqlResult<std::vector<KeyedEvent>> events_after(Reader& r, std::int64_t after_id,
                                                std::int64_t until_id, std::int64_t limit) {
  std::vector<KeyedEvent> out;
  auto st = r.db().prepare(
      "SELECT id, utc_ns, mono_ns, kind, sensor, detail FROM events WHERE id > ?1 AND id <= ?2 "
      "ORDER BY id LIMIT ?3",
      false);
  if (!st) return unexpected(std::move(st).error());
  st->bind(1, after_id);
  st->bind(2, until_id);
  st->bind(3, limit);
  int rc;
  while ((rc = st->step()) == SQLITE_ROW) {
    KeyedEvent e;
    e.id = st->col_int(0);
    e.event.time.utc_ns = st->col_int(1);
    e.event.time.mono_ns = st->col_int(2);
    e.kind = st->col_text(3);
    e.event.kind = event_kind_from_string(e.kind).value_or(EventKind::storage_note);
    e.event.sensor_id = st->col_text(4);
    e.event.detail = st->col_text(5);
    out.push_back(std::move(e));
  }
  if (rc != SQLITE_DONE) return unexpected(r.db().error("events after id"));
  return out;
}

SqlResult<std::optional<std::int64_t>> newest_event_id(Reader& r) {
  auto key =
      one_key(r.db(), "SELECT id, 0 FROM events ORDER BY id DESC LIMIT 1", nullptr, "newest event");
  if (!key) return unexpected(std::move(key).error());
  if (!*key) return std::optional<std::int64_t>();
  return std::optional<std::int64_t>((*key)->utc_ns);
}

SqlResult<std::optional<UplinkCursor>> uplink_cursor(Reader& r, const std::string& uplink,
                                                     const std::string& stream) {
  auto st = r.db().prepare(
      "SELECT key_utc_ns, key_sub, updated_utc_ns FROM uplink_cursors WHERE uplink = ?1 AND "
      "stream = ?2",
      false);
  if (!st) return unexpected(std::move(st).error());
  st->bind(1, std::string_view(uplink));
  st->bind(2, std::string_view(stream));
  const int rc = st->step();
  if (rc == SQLITE_DONE) return std::optional<UplinkCursor>();
  if (rc != SQLITE_ROW) return unexpected(r.db().error("uplink cursor"));
  UplinkCursor c;
  c.uplink = uplink;
  c.stream = stream;
  c.key_utc_ns = st->col_int(0);
  c.key_sub = st->col_int(1);
  c.updated_utc_ns = st->col_int(2);
  return std::optional<UplinkCursor>(std::move(c));
}

// The writer's side: one upsert per cursor item, in the batch's transaction (rare: the uplink
// enqueues a cursor at most once a second, so the statement is not kept prepared).
SqlStatus Writer::Impl::insert(const UplinkCursor& c) {
  auto st = db.prepare(
      "INSERT INTO uplink_cursors(uplink, stream, key_utc_ns, key_sub, updated_utc_ns) "
      "VALUES(?1, ?2, ?3, ?4, ?5) ON CONFLICT(uplink, stream) DO UPDATE SET "
      "key_utc_ns = excluded.key_utc_ns, key_sub = excluded.key_sub, "
      "updated_utc_ns = excluded.updated_utc_ns",
      false);
  if (!st) return unexpected(std::move(st).error());
  st->bind(1, std::string_view(c.uplink));
  st->bind(2, std::string_view(c.stream));
  st->bind(3, c.key_utc_ns);
  st->bind(4, c.key_sub);
  st->bind(5, c.updated_utc_ns);
  return db.run(*st, "upsert uplink cursor");
}

}  // namespace plumb::storage
