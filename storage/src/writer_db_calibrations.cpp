// SPDX-License-Identifier: Apache-2.0
// The writer's calibration records (writer_db.hpp; docs/storage.md): new calibrations,
// activations, and the recorrection of stored samples under a new calibration (with the
// rollups of their hours rebuilt). Export and restore: calibration_export.cpp.
#include <algorithm>
#include <nlohmann/json.hpp>
#include <string>

#include "plumb/storage/codec.hpp"
#include "writer_db.hpp"

namespace plumb::storage {

using namespace codec;

SqlResult<std::int64_t> Writer::Impl::add_calibration(const Calibration& c) {
  auto sensor = sensor_key(c.sensor_id);
  if (!sensor) return sensor;
  nlohmann::json params = nlohmann::json::array();
  for (const auto& p : c.parameters) {
    params.push_back({{"name", p.name}, {"value", p.value}, {"std_error", p.std_error}});
  }
  const std::string pj = params.dump();
  const std::string_view provenance =
      c.provenance_json.empty() ? std::string_view("{}") : std::string_view(c.provenance_json);
  auto r = db.exec_bound(
      "INSERT INTO calibrations(sensor, model, parameters_json, provenance_json, applied_by, "
      "applied_utc_ns) VALUES(?1,?2,?3,?4,?5,?6)",
      std::tuple{*sensor, std::string_view(c.model), std::string_view(pj), provenance,
                 std::string_view(c.applied_by),
                 c.applied_utc_ns != 0 ? c.applied_utc_ns : plumb::utc_ns()},
      "insert calibration");
  if (!r) return unexpected(std::move(r).error());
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
  return db.exec_bound(
      "INSERT INTO calibration_activations(sensor, calibration, activated_by, utc_ns, reason) "
      "VALUES(?1,?2,?3,?4,?5)",
      std::tuple{sensor, calibration, std::string_view(who), utc_ns, std::string_view(reason)},
      "insert activation");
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

}  // namespace plumb::storage
