// SPDX-License-Identifier: Apache-2.0
// The writer connection's SQL: inserts, rollup merges and rebuilds, calibrations, retention.
#include "writer_db.hpp"

#include <spdlog/spdlog.h>

#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>

#include "plumb/storage/codec.hpp"
#include "sample_row.hpp"

namespace plumb::storage {

using namespace codec;

Sample quantized(const Sample& s) {
  Sample q = s;
  q.x_deg = decode_or_nan(encode_angle(s.x_deg), kAngleUnitsPerDeg);
  q.y_deg = decode_or_nan(encode_angle(s.y_deg), kAngleUnitsPerDeg);
  if (q.corrected) {
    auto& c = *q.corrected;
    c.xt_deg = decode_or_nan(encode_angle(c.xt_deg), kAngleUnitsPerDeg);
    c.yt_deg = decode_or_nan(encode_angle(c.yt_deg), kAngleUnitsPerDeg);
    c.tilt_deg = decode_or_nan(encode_angle(c.tilt_deg), kAngleUnitsPerDeg);
    const auto az = encode_azimuth(c.lean_azimuth_deg);
    c.lean_azimuth_deg = az ? decode_azimuth(*az) : std::nan("");
  }
  if (q.temperature_c) {
    const auto t = encode(*q.temperature_c, kTempUnitsPerC);
    if (t)
      q.temperature_c = decode(*t, kTempUnitsPerC);
    else
      q.temperature_c.reset();
  }
  return q;
}

namespace {

void bind_axis(Stmt& st, int first, const AxisAcc& a) {
  if (a.n == 0) {
    for (int i = 0; i < 4; ++i) st.bind_null(first + i);
    return;
  }
  st.bind(first, a.mean);
  st.bind(first + 1, a.m2);
  st.bind(first + 2, a.min);
  st.bind(first + 3, a.max);
}

}  // namespace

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

SqlStatus Writer::Impl::load_rollup_state() {
  marks.clear();
  pending_rollups.clear();
  pending_upto.clear();
  pending_samples = 0;
  std::int64_t lowest = std::numeric_limits<std::int64_t>::max();
  {
    auto st = db.prepare("SELECT sensor, upto_utc_ns FROM rollup_marks", false);
    if (!st) return unexpected(std::move(st).error());
    int rc;
    while ((rc = st->step()) == SQLITE_ROW) {
      marks[st->col_int(0)] = st->col_int(1);
      lowest = std::min(lowest, st->col_int(1));
    }
    if (rc != SQLITE_DONE) return unexpected(db.error("load rollup marks"));
  }
  if (marks.empty()) return {};
  // Samples committed after the last rollup flush (a crash or power cut): back into memory.
  auto sel = db.prepare(std::string(kSampleSelect) + "WHERE s.utc_ns >= ?1", false);
  if (!sel) return unexpected(std::move(sel).error());
  sel->bind(1, lowest);
  int rc;
  while ((rc = sel->step()) == SQLITE_ROW) {
    const std::int64_t sensor = sel->col_int(13);
    const auto m = marks.find(sensor);
    const std::int64_t utc = sel->col_int(0);
    if (m == marks.end() || utc < m->second) continue;
    const StoredSample s = decode_sample_row(*sel, {});
    accumulate(pending_rollups[{sensor, kMinuteS, bucket_start_s(utc, kMinuteS)}], s.sample);
    accumulate(pending_rollups[{sensor, kHourS, bucket_start_s(utc, kHourS)}], s.sample);
    auto& up = pending_upto[sensor];
    up = std::max(up, utc + 1);
    ++pending_samples;
  }
  if (rc != SQLITE_DONE) return unexpected(db.error("recover pending rollups"));
  if (pending_samples > 0) {
    spdlog::info("storage: {} samples after the last rollup flush taken back into the rollups",
                 pending_samples);
  }
  return {};
}

SqlStatus Writer::Impl::write_marks(const std::unordered_map<std::int64_t, std::int64_t>& m) {
  for (const auto& [sensor, upto] : m) {
    upsert_mark.bind(1, sensor);
    upsert_mark.bind(2, upto);
    auto r = db.run(upsert_mark, "upsert rollup mark");
    upsert_mark.reset();
    if (!r) return r;
  }
  return {};
}

SqlStatus Writer::Impl::flush_rollups(
    const BucketMap* extra, const std::unordered_map<std::int64_t, std::int64_t>* extra_upto,
    std::unordered_map<std::int64_t, std::int64_t>& upto) {
  upto = pending_upto;
  const BucketMap* all = &pending_rollups;
  BucketMap merged;
  if (extra != nullptr && !extra->empty()) {
    merged = pending_rollups;
    for (const auto& [key, acc] : *extra) merged[key].merge(acc);
    all = &merged;
  }
  if (extra_upto != nullptr) {
    for (const auto& [sensor, u] : *extra_upto) upto[sensor] = std::max(upto[sensor], u);
  }
  for (const auto& [key, acc] : *all) {
    if (acc.x.n == 0) continue;
    if (auto st = merge_rollup(key, acc); !st) return st;
  }
  return write_marks(upto);
}

void Writer::Impl::rollups_flushed(const std::unordered_map<std::int64_t, std::int64_t>& upto) {
  pending_rollups.clear();
  pending_upto.clear();
  pending_samples = 0;
  for (const auto& [sensor, u] : upto) marks[sensor] = std::max(marks[sensor], u);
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
  auto st = db.prepare(
      "SELECT id, sensor, start_utc_ns FROM calibration_sessions WHERE end_utc_ns=0", false);
  if (!st) return unexpected(std::move(st).error());
  int rc;
  while ((rc = st->step()) == SQLITE_ROW)
    open_sessions[st->col_int(1)] = {st->col_int(0), st->col_int(2)};
  if (rc != SQLITE_DONE) return unexpected(db.error("load sessions"));
  return {};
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

SqlResult<bool> Writer::Impl::insert(const Sample& s, std::int64_t sensor) {
  if (auto c = follow_clock(s.time); !c) return unexpected(std::move(c).error());
  Stmt& st = insert_sample;
  st.bind(1, sensor);
  st.bind(2, s.time.utc_ns);
  st.bind(3, (s.time.utc_ns - s.time.mono_ns) - utc_minus_mono_ns);
  st.bind(4, boot_key);
  st.bind(5, encode_angle(s.x_deg));
  st.bind(6, encode_angle(s.y_deg));
  if (s.corrected) {
    st.bind(7, encode_angle(s.corrected->xt_deg));
    st.bind(8, encode_angle(s.corrected->yt_deg));
    st.bind(9, encode_angle(s.corrected->tilt_deg));
    st.bind(10, encode_azimuth(s.corrected->lean_azimuth_deg));
    st.bind(13, s.corrected->calibration_id);
  }
  if (s.temperature_c) st.bind(11, encode(*s.temperature_c, kTempUnitsPerC));
  st.bind(12, static_cast<std::int64_t>(s.quality));
  if (auto r = db.run(st, "insert sample"); !r) return unexpected(std::move(r).error());
  st.reset();
  const bool inserted = sqlite3_changes(db.get()) > 0;
  if (inserted) {
    if (auto it = open_sessions.find(sensor);
        it != open_sessions.end() && s.time.utc_ns >= it->second.second) {
      Stmt& r = insert_session_reading;
      r.bind(1, it->second.first);
      r.bind(2, s.time.utc_ns);
      r.bind(3, s.time.mono_ns);
      r.bind(4, encode_angle(s.x_deg));
      r.bind(5, encode_angle(s.y_deg));
      if (s.temperature_c) r.bind(6, encode(*s.temperature_c, kTempUnitsPerC));
      r.bind(7, static_cast<std::int64_t>(s.quality));
      if (auto e = db.run(r, "insert session reading"); !e) return unexpected(std::move(e).error());
      r.reset();
    }
  }
  return inserted;
}

SqlStatus Writer::Impl::insert(const Event& e) {
  Stmt& st = insert_event;
  st.bind(1, e.time.utc_ns);
  st.bind(2, e.time.mono_ns);
  st.bind(3, std::string_view(to_string(e.kind)));
  st.bind(4, std::string_view(e.sensor_id));
  st.bind(5, std::string_view(e.detail));
  auto r = db.run(st, "insert event");
  st.reset();
  return r;
}

SqlStatus Writer::Impl::insert(const SensorInfo& s) {
  Stmt& st = upsert_sensor;
  st.bind(1, std::string_view(s.sensor_id));
  st.bind(2, std::string_view(s.config_json));
  st.bind(3, std::string_view(s.state));
  st.bind(4, s.updated_utc_ns);
  auto r = db.run(st, "upsert sensor");
  st.reset();
  return r;
}

SqlStatus Writer::Impl::insert(const TowerValue& t) {
  Stmt& st = insert_tower;
  st.bind(1, std::string_view(t.tower_id));
  st.bind(2, t.utc_ns);
  st.bind(3, t.level);
  st.bind(4, encode_angle(t.xt_deg));
  st.bind(5, encode_angle(t.yt_deg));
  st.bind(6, encode(t.dx_t_m, kLengthUnitsPerM));
  st.bind(7, encode(t.dy_t_m, kLengthUnitsPerM));
  st.bind(8, encode(t.dn_m, kLengthUnitsPerM));
  st.bind(9, encode(t.de_m, kLengthUnitsPerM));
  auto r = db.run(st, "insert tower value");
  st.reset();
  return r;
}

SqlStatus Writer::Impl::merge_rollup(const BucketKey& key, const BucketAcc& acc) {
  BucketAcc merged;
  {
    Stmt& sel = select_rollup;
    sel.bind(1, std::get<0>(key));
    sel.bind(2, std::get<1>(key));
    sel.bind(3, std::get<2>(key));
    const int rc = sel.step();
    if (rc == SQLITE_ROW) {
      merged.x = read_axis(sel, 0, 1);
      merged.y = read_axis(sel, 0, 5);
      merged.xt = read_axis(sel, 9, 10);
      merged.yt = read_axis(sel, 9, 14);
    } else if (rc != SQLITE_DONE) {
      auto e = db.error("select rollup");
      sel.reset();
      return unexpected(std::move(e));
    }
    sel.reset();
  }
  merged.merge(acc);
  Stmt& up = upsert_rollup;
  up.bind(1, std::get<0>(key));
  up.bind(2, std::get<1>(key));
  up.bind(3, std::get<2>(key));
  up.bind(4, merged.x.n);
  bind_axis(up, 5, merged.x);
  bind_axis(up, 9, merged.y);
  up.bind(13, merged.xt.n);
  bind_axis(up, 14, merged.xt);
  bind_axis(up, 18, merged.yt);
  auto r = db.run(up, "upsert rollup");
  up.reset();
  return r;
}

SqlStatus Writer::Impl::rebuild_rollups(std::int64_t sensor, std::int64_t from_s,
                                        std::int64_t to_s) {
  auto del = db.prepare(
      "DELETE FROM rollups WHERE sensor=?1 AND period_s IN (60, 3600) AND bucket_s >= ?2 AND "
      "bucket_s < ?3",
      false);
  if (!del) return unexpected(std::move(del).error());
  del->bind(1, sensor);
  del->bind(2, from_s);
  del->bind(3, to_s);
  if (auto st = db.run(*del, "delete rollups"); !st) return st;
  auto sel = db.prepare(
      std::string(kSampleSelect) + "WHERE s.sensor=?1 AND s.utc_ns >= ?2 AND s.utc_ns < ?3", false);
  if (!sel) return unexpected(std::move(sel).error());
  sel->bind(1, sensor);
  sel->bind(2, from_s * 1'000'000'000);
  sel->bind(3, to_s * 1'000'000'000);
  BucketMap buckets;
  int rc;
  while ((rc = sel->step()) == SQLITE_ROW) {
    const StoredSample s = decode_sample_row(*sel, {});
    accumulate(buckets[{sensor, kMinuteS, bucket_start_s(s.sample.time.utc_ns, kMinuteS)}],
               s.sample);
    accumulate(buckets[{sensor, kHourS, bucket_start_s(s.sample.time.utc_ns, kHourS)}], s.sample);
  }
  if (rc != SQLITE_DONE) return unexpected(db.error("scan samples for rollups"));
  for (const auto& [key, acc] : buckets) {
    if (acc.x.n == 0) continue;
    if (auto st = merge_rollup(key, acc); !st) return st;
  }
  return {};
}

SqlResult<std::int64_t> Writer::Impl::add_calibration(const Calibration& c) {
  auto sensor = sensor_key(c.sensor_id);
  if (!sensor) return sensor;
  nlohmann::json params = nlohmann::json::array();
  for (const auto& p : c.parameters) {
    params.push_back({{"name", p.name}, {"value", p.value}, {"std_error", p.std_error}});
  }
  auto st = db.prepare(
      "INSERT INTO calibrations(sensor, model, parameters_json, provenance_json, applied_by, "
      "applied_utc_ns) VALUES(?1,?2,?3,?4,?5,?6)",
      false);
  if (!st) return unexpected(std::move(st).error());
  st->bind(1, *sensor);
  st->bind(2, std::string_view(c.model));
  const std::string pj = params.dump();
  st->bind(3, std::string_view(pj));
  st->bind(4, std::string_view(c.provenance_json.empty() ? std::string("{}") : c.provenance_json));
  st->bind(5, std::string_view(c.applied_by));
  st->bind(6, c.applied_utc_ns != 0 ? c.applied_utc_ns : plumb::utc_ns());
  if (auto r = db.run(*st, "insert calibration"); !r) return unexpected(std::move(r).error());
  return sqlite3_last_insert_rowid(db.get());
}

SqlStatus Writer::Impl::activate(std::int64_t sensor, std::int64_t calibration,
                                 const std::string& who, const std::string& reason,
                                 std::int64_t utc_ns) {
  if (calibration != 0) {
    auto chk = db.prepare("SELECT sensor FROM calibrations WHERE id=?1", false);
    if (!chk) return unexpected(std::move(chk).error());
    chk->bind(1, calibration);
    if (chk->step() != SQLITE_ROW || chk->col_int(0) != sensor) {
      return sql_fail(SQLITE_CONSTRAINT, "calibration " + std::to_string(calibration) +
                                             " does not exist for this sensor");
    }
  }
  auto st = db.prepare(
      "INSERT INTO calibration_activations(sensor, calibration, activated_by, utc_ns, reason) "
      "VALUES(?1,?2,?3,?4,?5)",
      false);
  if (!st) return unexpected(std::move(st).error());
  st->bind(1, sensor);
  st->bind(2, calibration);
  st->bind(3, std::string_view(who));
  st->bind(4, utc_ns);
  st->bind(5, std::string_view(reason));
  return db.run(*st, "insert activation");
}

SqlStatus Writer::Impl::recorrect(std::int64_t sensor, const std::vector<Recorrection>& updates) {
  if (updates.empty()) return {};
  auto st = db.prepare(
      "UPDATE samples SET xt_udeg=?1, yt_udeg=?2, tilt_udeg=?3, az_cdeg=?4, cal=?5 "
      "WHERE sensor=?6 AND utc_ns=?7",
      false);
  if (!st) return unexpected(std::move(st).error());
  std::int64_t lo = updates.front().utc_ns;
  std::int64_t hi = lo;
  for (const auto& u : updates) {
    st->reset();
    if (u.corrected) {
      st->bind(1, encode_angle(u.corrected->xt_deg));
      st->bind(2, encode_angle(u.corrected->yt_deg));
      st->bind(3, encode_angle(u.corrected->tilt_deg));
      st->bind(4, encode_azimuth(u.corrected->lean_azimuth_deg));
      st->bind(5, u.corrected->calibration_id);
    }
    st->bind(6, sensor);
    st->bind(7, u.utc_ns);
    if (auto r = db.run(*st, "recorrect sample"); !r) return r;
    lo = std::min(lo, u.utc_ns);
    hi = std::max(hi, u.utc_ns);
  }
  return rebuild_rollups(sensor, bucket_start_s(lo, kHourS), bucket_start_s(hi, kHourS) + kHourS);
}

SqlResult<std::int64_t> Writer::Impl::prune_step(const RetentionOptions& r, std::int64_t now_utc_ns,
                                                 std::int64_t volume_rows) {
  std::int64_t deleted = 0;
  std::vector<std::int64_t> sensors;
  {
    auto st = db.prepare("SELECT id FROM sensors", false);
    if (!st) return unexpected(std::move(st).error());
    while (st->step() == SQLITE_ROW) sensors.push_back(st->col_int(0));
  }
  // Delete at most n rows of one sensor older than cutoff, oldest first, via the primary key.
  auto del_samples = db.prepare(
      "DELETE FROM samples WHERE sensor=?1 AND utc_ns < ?2 AND utc_ns <= COALESCE((SELECT utc_ns "
      "FROM samples WHERE sensor=?1 AND utc_ns < ?2 ORDER BY utc_ns LIMIT 1 OFFSET ?3), ?2)",
      false);
  if (!del_samples) return unexpected(std::move(del_samples).error());
  auto del_rollups = db.prepare(
      "DELETE FROM rollups WHERE sensor=?1 AND period_s=?4 AND bucket_s < ?2 AND bucket_s <= "
      "COALESCE((SELECT bucket_s FROM rollups WHERE sensor=?1 AND period_s=?4 AND bucket_s < ?2 "
      "ORDER BY bucket_s LIMIT 1 OFFSET ?3), ?2)",
      false);
  if (!del_rollups) return unexpected(std::move(del_rollups).error());
  const std::int64_t step = std::max(1, r.prune_rows_per_step) - 1;
  auto run_delete = [&](Stmt& st, std::int64_t sensor, std::int64_t cutoff,
                        std::int64_t period) -> SqlStatus {
    st.reset();
    st.bind(1, sensor);
    st.bind(2, cutoff);
    st.bind(3, step);
    if (period != 0) st.bind(4, period);
    if (auto e = db.run(st, "prune"); !e) return e;
    deleted += sqlite3_changes(db.get());
    return {};
  };
  // The per-sensor deletes read the time-ordered key from the oldest row, skipping the other
  // sensors' rows: without a bound, a sensor with fewer than prune_rows_per_step rows due
  // (a silent one) would read every due row, or the whole table under the size bound. So
  // each step reads at most the oldest prune_rows_per_step x sensors rows (docs/storage.md
  // §3 "Retention"), computed only when something is due.
  std::optional<std::int64_t> window_end;
  auto window = [&]() -> SqlResult<std::int64_t> {
    if (window_end) return *window_end;
    auto st = db.prepare("SELECT utc_ns FROM samples ORDER BY utc_ns LIMIT 1 OFFSET ?1", false);
    if (!st) return unexpected(std::move(st).error());
    st->bind(1, std::max<std::int64_t>(1, r.prune_rows_per_step) *
                    std::max<std::int64_t>(1, static_cast<std::int64_t>(sensors.size())));
    const int rc = st->step();
    if (rc == SQLITE_ROW) {
      window_end = st->col_int(0) + 1;
    } else if (rc == SQLITE_DONE) {
      window_end = std::numeric_limits<std::int64_t>::max();
    } else {
      return unexpected(db.error("prune window"));
    }
    return *window_end;
  };
  std::optional<std::int64_t> oldest_raw;
  {
    auto st = db.prepare("SELECT utc_ns FROM samples ORDER BY utc_ns LIMIT 1", false);
    if (!st) return unexpected(std::move(st).error());
    if (st->step() == SQLITE_ROW) oldest_raw = st->col_int(0);
  }
  const std::int64_t raw_cutoff = now_utc_ns - r.raw_keep_s * 1'000'000'000;
  for (const auto sensor : sensors) {
    if (r.raw_keep_s > 0 && oldest_raw && *oldest_raw < raw_cutoff) {
      auto end = window();
      if (!end) return unexpected(std::move(end).error());
      if (auto e = run_delete(*del_samples, sensor, std::min(raw_cutoff, *end), 0); !e)
        return unexpected(std::move(e).error());
    }
    if (r.minute_keep_s > 0) {
      if (auto e = run_delete(*del_rollups, sensor, now_utc_ns / 1'000'000'000 - r.minute_keep_s,
                              kMinuteS);
          !e)
        return unexpected(std::move(e).error());
    }
    if (r.hour_keep_s > 0) {
      if (auto e =
              run_delete(*del_rollups, sensor, now_utc_ns / 1'000'000'000 - r.hour_keep_s, kHourS);
          !e)
        return unexpected(std::move(e).error());
    }
  }
  if (r.events_keep_s > 0) {
    auto st = db.prepare(
        "DELETE FROM events WHERE id IN (SELECT id FROM events WHERE utc_ns < ?1 "
        "ORDER BY utc_ns LIMIT ?2)",
        false);
    if (!st) return unexpected(std::move(st).error());
    st->bind(1, now_utc_ns - r.events_keep_s * 1'000'000'000);
    st->bind(2, r.prune_rows_per_step);
    if (auto e = db.run(*st, "prune events"); !e) return unexpected(std::move(e).error());
    deleted += sqlite3_changes(db.get());
  }
  if (volume_rows > 0) {
    // Short of space on the volume: the oldest rows of all sensors. Samples are clustered by
    // time (schema v2), so these rows fill whole leaf pages, which go to the free list and
    // are reused by the next commits; deleting one sensor's rows would free hardly a page.
    auto st = db.prepare(
        "DELETE FROM samples WHERE utc_ns < COALESCE((SELECT utc_ns FROM samples ORDER BY "
        "utc_ns LIMIT 1 OFFSET ?1), (SELECT MAX(utc_ns) FROM samples))",
        false);
    if (!st) return unexpected(std::move(st).error());
    st->bind(1, volume_rows);
    if (auto e = db.run(*st, "prune for the volume"); !e) return unexpected(std::move(e).error());
    deleted += sqlite3_changes(db.get());
  }
  if (r.max_db_bytes > 0) {
    auto pages = db.query_int("PRAGMA page_count");
    auto free_pages = db.query_int("PRAGMA freelist_count");
    auto page_size = db.query_int("PRAGMA page_size");
    if (!pages || !free_pages || !page_size) return sql_fail(SQLITE_IOERR, "size query failed");
    if ((*pages - *free_pages) * *page_size > r.max_db_bytes) {
      // Over the size bound: the sensor with the oldest raw sample loses its oldest rows.
      // Samples are clustered by time (schema v2): the first row is the oldest.
      auto st = db.prepare("SELECT sensor FROM samples ORDER BY utc_ns LIMIT 1", false);
      if (!st) return unexpected(std::move(st).error());
      if (st->step() == SQLITE_ROW) {
        const std::int64_t sensor = st->col_int(0);
        auto end = window();
        if (!end) return unexpected(std::move(end).error());
        if (auto e = run_delete(*del_samples, sensor, *end, 0); !e)
          return unexpected(std::move(e).error());
      }
    }
  }
  return deleted;
}

}  // namespace plumb::storage
