// SPDX-License-Identifier: Apache-2.0
// How samples, rollups and tower values rows are selected and decoded (shared by the writer
// and readers).
#pragma once

#include "plumb/storage/codec.hpp"
#include "plumb/storage/rollup.hpp"
#include "plumb/storage/sqlite.hpp"
#include "plumb/storage/types.hpp"

namespace plumb::storage {

// Columns 0..13 of every sample query (13 = the sensor key); FROM samples s JOIN boots b.
inline constexpr const char* kSampleSelect =
    "SELECT s.utc_ns, s.utc_ns - b.utc_minus_mono_ns - s.mono_d_ns, b.boot_id, s.x_udeg, "
    "s.y_udeg, s.xt_udeg, s.yt_udeg, s.tilt_udeg, s.az_cdeg, s.temp_cc, s.quality, s.cal, "
    "b.id, s.sensor FROM samples s JOIN boots b ON b.id = s.boot ";

inline StoredSample decode_sample_row(const Stmt& st, const std::string& sensor_id) {
  using namespace codec;
  StoredSample out;
  Sample& s = out.sample;
  s.sensor_id = sensor_id;
  s.time.utc_ns = st.col_int(0);
  s.time.mono_ns = st.col_int(1);
  out.boot_id = st.col_text(2);
  s.x_deg = decode_or_nan(st.col_opt_int(3), kAngleUnitsPerDeg);
  s.y_deg = decode_or_nan(st.col_opt_int(4), kAngleUnitsPerDeg);
  if (!st.is_null(11)) {
    CorrectedTilt c;
    c.xt_deg = decode_or_nan(st.col_opt_int(5), kAngleUnitsPerDeg);
    c.yt_deg = decode_or_nan(st.col_opt_int(6), kAngleUnitsPerDeg);
    c.tilt_deg = decode_or_nan(st.col_opt_int(7), kAngleUnitsPerDeg);
    c.lean_azimuth_deg = st.is_null(8) ? std::nan("") : decode_azimuth(st.col_int(8));
    c.calibration_id = st.col_int(11);
    s.corrected = c;
  }
  if (!st.is_null(9)) s.temperature_c = decode(st.col_int(9), kTempUnitsPerC);
  s.quality = static_cast<std::uint32_t>(st.col_int(10));
  return out;
}

// A row of "SELECT utc_ns, level, xt_udeg, yt_udeg, dx_t_um, dy_t_um, dn_um, de_um FROM
// tower_values" (the tower's reads and the outbox).
inline TowerValue decode_tower_value_row(const Stmt& st, const std::string& tower_id) {
  using namespace codec;
  TowerValue t;
  t.tower_id = tower_id;
  t.utc_ns = st.col_int(0);
  t.level = static_cast<int>(st.col_int(1));
  t.xt_deg = decode_or_nan(st.col_opt_int(2), kAngleUnitsPerDeg);
  t.yt_deg = decode_or_nan(st.col_opt_int(3), kAngleUnitsPerDeg);
  t.dx_t_m = decode_or_nan(st.col_opt_int(4), kLengthUnitsPerM);
  t.dy_t_m = decode_or_nan(st.col_opt_int(5), kLengthUnitsPerM);
  t.dn_m = decode_or_nan(st.col_opt_int(6), kLengthUnitsPerM);
  t.de_m = decode_or_nan(st.col_opt_int(7), kLengthUnitsPerM);
  return t;
}

// One axis accumulator of a rollups row: n in n_col, then mean, m2, min, max from `first`.
inline AxisAcc read_axis(const Stmt& st, int n_col, int first) {
  AxisAcc a;
  a.n = st.col_int(n_col);
  if (a.n == 0) return a;
  a.mean = st.col_double(first);
  a.m2 = st.col_double(first + 1);
  a.min = st.col_double(first + 2);
  a.max = st.col_double(first + 3);
  return a;
}

}  // namespace plumb::storage
