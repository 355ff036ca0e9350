// SPDX-License-Identifier: Apache-2.0
// The writer's inserts (writer_db.hpp): samples (with their calibration-session reading),
// events, sensor rows and tower values, in scaled integers (plumb/storage/codec.hpp).
#include "plumb/storage/codec.hpp"
#include "writer_db.hpp"

namespace plumb::storage {

using namespace codec;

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

// Db::run resets the kept statements (and clears their bindings) after each step.
SqlStatus Writer::Impl::insert(const Event& e) {
  insert_event.bind_all(e.time.utc_ns, e.time.mono_ns, std::string_view(to_string(e.kind)),
                        std::string_view(e.sensor_id), std::string_view(e.detail));
  return db.run(insert_event, "insert event");
}

SqlStatus Writer::Impl::insert(const SensorInfo& s) {
  upsert_sensor.bind_all(std::string_view(s.sensor_id), std::string_view(s.config_json),
                         std::string_view(s.state), s.updated_utc_ns);
  return db.run(upsert_sensor, "upsert sensor");
}

SqlStatus Writer::Impl::insert(const TowerValue& t) {
  insert_tower.bind_all(std::string_view(t.tower_id), t.utc_ns, t.level, encode_angle(t.xt_deg),
                        encode_angle(t.yt_deg), encode(t.dx_t_m, kLengthUnitsPerM),
                        encode(t.dy_t_m, kLengthUnitsPerM), encode(t.dn_m, kLengthUnitsPerM),
                        encode(t.de_m, kLengthUnitsPerM));
  return db.run(insert_tower, "insert tower value");
}

}  // namespace plumb::storage
