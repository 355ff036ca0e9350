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
  auto done =
      db.for_each_row("SELECT id, name FROM sensors", std::tuple{}, "sensor names",
                      [&](const Stmt& row) { out.emplace(row.col_int(0), row.col_text(1)); });
  if (!done) return unexpected(std::move(done).error());
  return out;
}

// The key (columns 0 and 1) of the one row sql selects, if any.
template <class... T>
SqlResult<std::optional<OutboxKey>> one_key(Db& db, const char* sql, const std::tuple<T...>& binds,
                                            const char* what) {
  return db.first_row(sql, binds, what, [](const Stmt& row) {
    return OutboxKey{row.col_int(0), row.col_int(1)};
  });
}

}  // namespace

SqlResult<std::vector<KeyedSample>> samples_after(Reader& r, OutboxKey after, OutboxKey until,
                                                  std::int64_t limit) {
  auto names = sensor_names(r.db());
  if (!names) return unexpected(std::move(names).error());
  // The primary key is (utc_ns, sensor): a range of it, read in key order.
  return r.db().all_rows(
      std::string(kSampleSelect) +
          "WHERE (s.utc_ns, s.sensor) > (?1, ?2) AND (s.utc_ns, s.sensor) <= (?3, ?4) "
          "ORDER BY s.utc_ns, s.sensor LIMIT ?5",
      std::tuple{after.utc_ns, after.sub, until.utc_ns, until.sub, limit}, "samples after key",
      [&](const Stmt& row) {
        const std::int64_t sensor = row.col_int(13);
        const auto it = names->find(sensor);
        KeyedSample k;
        k.key = {row.col_int(0), sensor};
        k.stored = decode_sample_row(row, it != names->end() ? it->second : std::to_string(sensor));
        return k;
      });
}

SqlResult<std::optional<OutboxKey>> newest_sample_key(Reader& r) {
  return one_key(r.db(),
                 "SELECT utc_ns, sensor FROM samples ORDER BY utc_ns DESC, sensor DESC "
                 "LIMIT 1",
                 std::tuple{}, "newest sample");
}

SqlResult<std::optional<OutboxKey>> oldest_sample_key(Reader& r) {
  return one_key(r.db(), "SELECT utc_ns, sensor FROM samples ORDER BY utc_ns, sensor LIMIT 1",
                 std::tuple{}, "oldest sample");
}

SqlResult<std::vector<KeyedTowerValue>> tower_values_after(Reader& r, const std::string& tower,
                                                           OutboxKey after, OutboxKey until,
                                                           std::int64_t limit) {
  return r.db().all_rows(
      "SELECT utc_ns, level, xt_udeg, yt_udeg, dx_t_um, dy_t_um, dn_um, de_um FROM tower_values "
      "WHERE tower = ?1 AND (utc_ns, level) > (?2, ?3) AND (utc_ns, level) <= (?4, ?5) "
      "ORDER BY utc_ns, level LIMIT ?6",
      std::tuple{std::string_view(tower), after.utc_ns, after.sub, until.utc_ns, until.sub, limit},
      "tower values after key", [&](const Stmt& row) {
        KeyedTowerValue k;
        k.key = {row.col_int(0), row.col_int(1)};
        k.value = decode_tower_value_row(row, tower);
        return k;
      });
}

SqlResult<std::optional<OutboxKey>> newest_tower_key(Reader& r, const std::string& tower) {
  return one_key(r.db(),
                 "SELECT utc_ns, level FROM tower_values WHERE tower = ?1 ORDER BY "
                 "utc_ns DESC, level DESC LIMIT 1",
                 std::tuple{std::string_view(tower)}, "newest tower value");
}

SqlResult<std::vector<KeyedEvent>> events_after(Reader& r, std::int64_t after_id,
                                                std::int64_t until_id, std::int64_t limit) {
  return r.db().all_rows(
      "SELECT id, utc_ns, mono_ns, kind, sensor, detail FROM events WHERE id > ?1 AND id <= ?2 "
      "ORDER BY id LIMIT ?3",
      std::tuple{after_id, until_id, limit}, "events after id", [](const Stmt& row) {
        KeyedEvent e;
        e.id = row.col_int(0);
        e.event.time.utc_ns = row.col_int(1);
        e.event.time.mono_ns = row.col_int(2);
        e.kind = row.col_text(3);
        e.event.kind = event_kind_from_string(e.kind).value_or(EventKind::storage_note);
        e.event.sensor_id = row.col_text(4);
        e.event.detail = row.col_text(5);
        return e;
      });
}

SqlResult<std::optional<std::int64_t>> newest_event_id(Reader& r) {
  auto key = one_key(r.db(), "SELECT id, 0 FROM events ORDER BY id DESC LIMIT 1", std::tuple{},
                     "newest event");
  if (!key) return unexpected(std::move(key).error());
  if (!*key) return std::optional<std::int64_t>();
  return std::optional<std::int64_t>((*key)->utc_ns);
}

SqlResult<std::optional<UplinkCursor>> uplink_cursor(Reader& r, const std::string& uplink,
                                                     const std::string& stream) {
  return r.db().first_row(
      "SELECT key_utc_ns, key_sub, updated_utc_ns FROM uplink_cursors WHERE uplink = ?1 AND "
      "stream = ?2",
      std::tuple{std::string_view(uplink), std::string_view(stream)}, "uplink cursor",
      [&](const Stmt& row) {
        UplinkCursor c;
        c.uplink = uplink;
        c.stream = stream;
        c.key_utc_ns = row.col_int(0);
        c.key_sub = row.col_int(1);
        c.updated_utc_ns = row.col_int(2);
        return c;
      });
}

// The writer's side: one upsert per cursor item, in the batch's transaction (rare: the uplink
// enqueues a cursor at most once a second, so the statement is not kept prepared).
SqlStatus Writer::Impl::insert(const UplinkCursor& c) {
  return db.exec_bound(
      "INSERT INTO uplink_cursors(uplink, stream, key_utc_ns, key_sub, updated_utc_ns) "
      "VALUES(?1, ?2, ?3, ?4, ?5) ON CONFLICT(uplink, stream) DO UPDATE SET "
      "key_utc_ns = excluded.key_utc_ns, key_sub = excluded.key_sub, "
      "updated_utc_ns = excluded.updated_utc_ns",
      std::tuple{std::string_view(c.uplink), std::string_view(c.stream), c.key_utc_ns, c.key_sub,
                 c.updated_utc_ns},
      "upsert uplink cursor");
}

}  // namespace plumb::storage
