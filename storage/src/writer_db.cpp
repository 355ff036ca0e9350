// SPDX-License-Identifier: Apache-2.0
// The writer's connection (writer_db.hpp): its prepared statements, the boot it registers,
// sensor keys, open calibration sessions, and the in-memory ids kept in step with COMMIT
// and rollback. The SQL of each kind of write is in writer_db_*.cpp.
#include "writer_db.hpp"

#include <cstdlib>

namespace plumb::storage {

SqlResult<std::unique_ptr<Writer::Impl>> Writer::Impl::create(Db db, const std::string& boot_id,
                                                              bool& new_boot) {
  auto impl = std::make_unique<Impl>();
  impl->db = std::move(db);
  Db& d = impl->db;
  struct S {
    Stmt* st;
    const char* sql;
  };
  const S stmts[] = {
      {&impl->insert_sample,
       "INSERT OR IGNORE INTO samples(sensor, utc_ns, mono_d_ns, boot, x_udeg, y_udeg, xt_udeg, "
       "yt_udeg, tilt_udeg, az_cdeg, temp_cc, quality, cal) "
       "VALUES(?1,?2,?3,?4,?5,?6,?7,?8,?9,?10,?11,?12,?13)"},
      {&impl->insert_sensor_name, "INSERT OR IGNORE INTO sensors(name) VALUES(?1)"},
      {&impl->insert_boot,
       "INSERT OR IGNORE INTO boots(boot_id, first_utc_ns, utc_minus_mono_ns) VALUES(?1,?2,?3)"},
      {&impl->select_sensor_key, "SELECT id FROM sensors WHERE name=?1"},
      {&impl->upsert_sensor,
       "INSERT INTO sensors(name, config_json, state, updated_utc_ns) VALUES(?1,?2,?3,?4) "
       "ON CONFLICT(name) DO UPDATE SET config_json=excluded.config_json, state=excluded.state, "
       "updated_utc_ns=excluded.updated_utc_ns"},
      {&impl->insert_event,
       "INSERT INTO events(utc_ns, mono_ns, kind, sensor, detail) VALUES(?1,?2,?3,?4,?5)"},
      {&impl->insert_tower,
       "INSERT OR REPLACE INTO tower_values(tower, utc_ns, level, xt_udeg, yt_udeg, dx_t_um, "
       "dy_t_um, dn_um, de_um) VALUES(?1,?2,?3,?4,?5,?6,?7,?8,?9)"},
      {&impl->select_rollup,
       "SELECT n, x_mean, x_m2, x_min, x_max, y_mean, y_m2, y_min, y_max, nc, xt_mean, xt_m2, "
       "xt_min, xt_max, yt_mean, yt_m2, yt_min, yt_max FROM rollups "
       "WHERE sensor=?1 AND period_s=?2 AND bucket_s=?3"},
      {&impl->upsert_rollup,
       "INSERT OR REPLACE INTO rollups VALUES(?1,?2,?3,?4,?5,?6,?7,?8,?9,?10,?11,?12,?13,?14,?15,"
       "?16,?17,?18,?19,?20,?21)"},
      {&impl->upsert_mark,
       "INSERT INTO rollup_marks(sensor, upto_utc_ns) VALUES(?1,?2) ON CONFLICT(sensor) DO "
       "UPDATE SET upto_utc_ns=MAX(upto_utc_ns, excluded.upto_utc_ns)"},
      {&impl->insert_session_reading,
       "INSERT OR IGNORE INTO session_readings(session, utc_ns, mono_ns, x_udeg, y_udeg, temp_cc, "
       "quality) VALUES(?1,?2,?3,?4,?5,?6,?7)"},
  };
  for (const auto& s : stmts) {
    auto st = d.prepare(s.sql);
    if (!st) return unexpected(std::move(st).error());
    *s.st = std::move(*st);
  }
  // Register this boot. utc - mono is nearly constant within a boot, so samples store only
  // their deviation from this boot's value (a few bytes instead of 8).
  const Timestamp now = plumb::now();
  impl->boot_id = boot_id;
  {
    Transaction tx(d);
    if (auto st = tx.begin_immediate(); !st) return unexpected(std::move(st).error());
    auto sel = d.prepare(
        "SELECT id, utc_minus_mono_ns FROM boots WHERE boot_id=?1 ORDER BY id DESC LIMIT 1", false);
    if (!sel) return unexpected(std::move(sel).error());
    sel->bind(1, std::string_view(boot_id));
    int rc = sel->step();
    if (rc == SQLITE_ROW) {
      impl->boot_key = sel->col_int(0);
      impl->utc_minus_mono_ns = sel->col_int(1);
      new_boot = false;
    } else if (rc == SQLITE_DONE) {
      auto ins = d.prepare(
          "INSERT INTO boots(boot_id, first_utc_ns, utc_minus_mono_ns) VALUES(?1,?2,?3)", false);
      if (!ins) return unexpected(std::move(ins).error());
      ins->bind(1, std::string_view(boot_id));
      ins->bind(2, now.utc_ns);
      ins->bind(3, now.utc_ns - now.mono_ns);
      if (auto st = d.run(*ins, "insert boot"); !st) return unexpected(std::move(st).error());
      impl->boot_key = sqlite3_last_insert_rowid(d.get());
      impl->utc_minus_mono_ns = now.utc_ns - now.mono_ns;
      new_boot = true;
    } else {
      return unexpected(d.error("select boot"));
    }
    if (auto st = tx.commit(); !st) return unexpected(std::move(st).error());
  }
  if (auto st = impl->load_open_sessions(); !st) return unexpected(std::move(st).error());
  if (auto st = impl->load_rollup_state(); !st) return unexpected(std::move(st).error());
  impl->on_commit();
  return impl;
}

void Writer::Impl::on_commit() noexcept {
  committed_boot_key = boot_key;
  committed_utc_minus_mono_ns = utc_minus_mono_ns;
}

void Writer::Impl::on_rollback() noexcept {
  sensor_keys.clear();
  boot_key = committed_boot_key;
  utc_minus_mono_ns = committed_utc_minus_mono_ns;
}

SqlStatus Writer::Impl::follow_clock(const Timestamp& t) {
  const std::int64_t offset = t.utc_ns - t.mono_ns;
  if (std::llabs(offset - utc_minus_mono_ns) <= kClockStepNs) return {};
  insert_boot.bind(1, std::string_view(boot_id));
  insert_boot.bind(2, t.utc_ns);
  insert_boot.bind(3, offset);
  if (auto st = db.run(insert_boot, "insert boot epoch"); !st) return st;
  auto sel = db.prepare("SELECT id FROM boots WHERE boot_id=?1 AND utc_minus_mono_ns=?2", false);
  if (!sel) return unexpected(std::move(sel).error());
  sel->bind(1, std::string_view(boot_id));
  sel->bind(2, offset);
  if (sel->step() != SQLITE_ROW) return unexpected(db.error("select boot epoch"));
  boot_key = sel->col_int(0);
  utc_minus_mono_ns = offset;
  return {};
}

SqlStatus Writer::Impl::load_open_sessions() {
  open_sessions.clear();
  return db.for_each_row(
      "SELECT id, sensor, start_utc_ns FROM calibration_sessions WHERE end_utc_ns=0", std::tuple{},
      "load sessions", [&](const Stmt& row) {
        open_sessions[row.col_int(1)] = {row.col_int(0), row.col_int(2)};
      });
}

SqlResult<std::int64_t> Writer::Impl::sensor_key(const std::string& name) {
  if (auto it = sensor_keys.find(name); it != sensor_keys.end()) return it->second;
  insert_sensor_name.bind(1, std::string_view(name));
  if (auto st = db.run(insert_sensor_name, "insert sensor"); !st)
    return unexpected(std::move(st).error());
  select_sensor_key.bind(1, std::string_view(name));
  const int rc = select_sensor_key.step();
  if (rc != SQLITE_ROW) {
    auto e = db.error("select sensor");
    select_sensor_key.reset();
    return unexpected(std::move(e));
  }
  const std::int64_t key = select_sensor_key.col_int(0);
  select_sensor_key.reset();
  sensor_keys.emplace(name, key);
  return key;
}

}  // namespace plumb::storage
