// SPDX-License-Identifier: Apache-2.0
// The reading pipeline: mapping, calibration, corrected tilt, tower values (pipeline.hpp).
#include "plumb/daemon/pipeline.hpp"

#include <fmt/format.h>

#include <cmath>

#include "plumb/protocol/calibration_document.hpp"

namespace plumb::daemon {
namespace {

std::optional<double> parameter(const storage::Calibration& c, std::string_view name) {
  for (const auto& p : c.parameters) {
    if (p.name == name) return p.value;
  }
  return std::nullopt;
}

}  // namespace

model::BaseSegment base_segment(config::TowerBase base) noexcept {
  return base == config::TowerBase::rotating ? model::BaseSegment::rotating
                                             : model::BaseSegment::fixed;
}

Result<ActiveCalibration> from_stored(const storage::Calibration& stored) {
  ActiveCalibration a;
  a.id = stored.id;
  a.calibration.id = std::to_string(stored.id);
  auto need = [&](std::string_view name) -> Result<double> {
    if (auto v = parameter(stored, name); v && std::isfinite(*v)) return *v;
    return fail(Errc::invalid_argument,
                fmt::format("calibration {} of sensor {} ({}): parameter {} missing or not "
                            "finite",
                            stored.id, stored.sensor_id, stored.model, name));
  };
  if (stored.model == protocol::kModelAdditive) {
    a.calibration.model = model::CalibrationModelKind::additive;
    auto p = need(protocol::kParamPitchCorrectionDeg);
    auto r = need(protocol::kParamRollCorrectionDeg);
    if (!p) return unexpected(std::move(p).error());
    if (!r) return unexpected(std::move(r).error());
    a.calibration.pitch_correction_deg = *p;
    a.calibration.roll_correction_deg = *r;
  } else if (stored.model == protocol::kModelMounting) {
    a.calibration.model = model::CalibrationModelKind::mounting;
    auto y = need(protocol::kParamYawDeg);
    auto kx = need(protocol::kParamOffsetXDeg);
    auto ky = need(protocol::kParamOffsetYDeg);
    if (!y) return unexpected(std::move(y).error());
    if (!kx) return unexpected(std::move(kx).error());
    if (!ky) return unexpected(std::move(ky).error());
    a.calibration.yaw_deg = *y;
    a.calibration.offset_x_deg = *kx;
    a.calibration.offset_y_deg = *ky;
  } else {
    return fail(Errc::invalid_argument,
                fmt::format("calibration {} of sensor {}: unknown model '{}' (additive or "
                            "mounting)",
                            stored.id, stored.sensor_id, stored.model));
  }
  return a;
}

model::SensorSetup sensor_setup(const config::Config& cfg, const config::Sensor& sensor,
                                const ActiveCalibration& calibration) {
  model::SensorSetup s;
  s.type = sensor.type == config::SensorType::atan ? model::SensorType::atan_type
                                                   : model::SensorType::asin_type;
  auto axis = [](const config::AxisSource& a) {
    return model::AxisSource{a.from_device_y ? model::DeviceAxis::y : model::DeviceAxis::x,
                             a.negate};
  };
  s.mapping.x = axis(sensor.x);
  s.mapping.y = axis(sensor.y);
  if (sensor.temperature) {  // applied before the calibration (conventions.md §6)
    s.temperature = model::TemperatureCompensation{sensor.temperature->coeff_x_deg_per_c,
                                                   sensor.temperature->coeff_y_deg_per_c,
                                                   sensor.temperature->ref_c};
  }
  s.calibration = calibration.calibration;
  s.platform_yaw_deg = sensor.nominal_yaw_deg;
  s.tower_x_azimuth_deg = cfg.tower.x_azimuth_deg;
  // The surveyed bracket-to-tower offset when configured (conventions.md §6); without one
  // every result carries bracket_offset_known = false and outputs say "unknown".
  if (sensor.bracket) {
    s.bracket = model::BracketOffset{sensor.bracket->x_deg, sensor.bracket->y_deg,
                                     sensor.bracket->yaw_correction_deg};
  }
  return s;
}

Result<Pipeline> Pipeline::create(const config::Config& cfg,
                                  const std::map<std::string, ActiveCalibration>& calibrations) {
  Pipeline p(cfg);
  for (std::size_t i = 0; i < p.cfg_.sensors.size(); ++i) {
    const auto& sc = p.cfg_.sensors[i];
    ActiveCalibration cal;
    if (auto it = calibrations.find(sc.id); it != calibrations.end()) cal = it->second;
    auto plan = model::ApplyPlan::make(sensor_setup(p.cfg_, sc, cal));
    if (!plan) {
      return fail(Errc::invalid_argument,
                  fmt::format("sensor {}: {}", sc.id, plan.error().message));
    }
    p.sensors_.emplace(sc.id, SensorState{i, *plan, cal.id, std::nullopt, MonoTime{}, 0});
  }
  return p;
}

Status Pipeline::set_calibration(const std::string& sensor_id,
                                 const ActiveCalibration& calibration) {
  auto it = sensors_.find(sensor_id);
  if (it == sensors_.end()) {
    return fail(Errc::not_found, fmt::format("no sensor '{}' is configured", sensor_id));
  }
  auto plan = model::ApplyPlan::make(
      sensor_setup(cfg_, cfg_.sensors[it->second.config_index], calibration));
  if (!plan) return fail(plan.error().code, plan.error().message);
  it->second.plan = *plan;
  it->second.calibration_id = calibration.id;
  it->second.last_good.reset();  // mixing two calibrations in one tower value is wrong
  return {};
}

std::int64_t Pipeline::calibration_id(const std::string& sensor_id) const {
  auto it = sensors_.find(sensor_id);
  return it == sensors_.end() ? 0 : it->second.calibration_id;
}

std::vector<std::string> Pipeline::sensor_ids() const {
  std::vector<std::string> ids;
  for (const auto& [id, st] : sensors_) ids.push_back(id);
  return ids;
}

bool Pipeline::recorrect(storage::Sample& s) const {
  if (s.corrected && s.corrected->calibration_id != 0) return false;
  if ((s.quality & kQualityBadMask) != 0) return false;
  auto it = sensors_.find(s.sensor_id);
  if (it == sensors_.end() || it->second.calibration_id == 0) return false;
  const model::TowerTilt t = it->second.plan.apply(s.x_deg, s.y_deg, s.temperature_c);
  if (t.status != model::ApplyStatus::ok) return false;
  if (t.temperature_missing) s.quality |= kQualityNoTemperature;
  s.corrected = storage::CorrectedTilt{t.xt_deg, t.yt_deg, t.tilt_deg, t.lean_azimuth_deg,
                                       it->second.calibration_id};
  return true;
}

storage::Sample Pipeline::process(const RawReading& r) {
  storage::Sample s;
  s.sensor_id = r.sensor_id;
  s.time = r.time;
  s.x_deg = r.x_deg;
  s.y_deg = r.y_deg;
  s.temperature_c = r.temperature_c;
  s.quality = r.quality;
  auto it = sensors_.find(r.sensor_id);
  if (it == sensors_.end() || (r.quality & kQualityBadMask) != 0) return s;
  SensorState& st = it->second;
  const model::TowerTilt t = st.plan.apply(r.x_deg, r.y_deg, r.temperature_c);
  if (t.temperature_missing) s.quality |= kQualityNoTemperature;
  if (t.status != model::ApplyStatus::ok) {
    s.quality |=
        t.status == model::ApplyStatus::invalid_input ? kQualityNonFinite : kQualityOutOfRange;
    return s;
  }
  s.corrected =
      storage::CorrectedTilt{t.xt_deg, t.yt_deg, t.tilt_deg, t.lean_azimuth_deg, st.calibration_id};
  st.last_good = t;
  st.last_good_at = mono_time(r.time.mono_ns);
  st.last_good_utc_ns = r.time.utc_ns;
  return s;
}

std::optional<TowerSnapshot> Pipeline::tower(MonoTime now, Nanos max_age) const {
  TowerSnapshot snap;
  snap.bracket_offset_known = true;
  std::vector<model::LevelSlope> slopes;
  for (const auto& level : cfg_.levels) {  // sorted bottom up by the loader
    LevelTilt lt;
    lt.level = level.name;
    lt.height_m = level.height_m;
    for (const auto& [id, st] : sensors_) {
      if (cfg_.sensors[st.config_index].level != level.name || !st.last_good) continue;
      if (now - st.last_good_at > max_age) continue;
      const auto& t = *st.last_good;
      lt.xt_deg += t.xt_deg;
      lt.yt_deg += t.yt_deg;
      lt.slope_xt += t.slope_xt;
      lt.slope_yt += t.slope_yt;
      snap.bracket_offset_known = snap.bracket_offset_known && t.bracket_offset_known;
      snap.utc_ns = std::max(snap.utc_ns, st.last_good_utc_ns);
      ++lt.sensors;
    }
    if (lt.sensors == 0) return std::nullopt;
    const double n = lt.sensors;
    lt.xt_deg /= n;
    lt.yt_deg /= n;
    lt.slope_xt /= n;
    lt.slope_yt /= n;
    slopes.push_back({lt.height_m, lt.slope_xt, lt.slope_yt});
    snap.levels.push_back(std::move(lt));
  }
  if (slopes.empty()) return std::nullopt;
  auto profile = model::tower_profile(slopes, cfg_.tower.height_m, cfg_.tower.x_azimuth_deg,
                                      base_segment(cfg_.tower.base));
  if (!profile) return std::nullopt;
  snap.base = base_segment(cfg_.tower.base);
  snap.at_levels = profile->at_levels;
  snap.top = profile->top;
  return snap;
}

std::vector<storage::TowerValue> Pipeline::tower_rows(const TowerSnapshot& snap) const {
  return daemon::tower_rows(cfg_.tower.id, snap);
}

std::vector<storage::TowerValue> tower_rows(const std::string& tower_id,
                                            const TowerSnapshot& snap) {
  std::vector<storage::TowerValue> rows;
  for (std::size_t i = 0; i < snap.levels.size(); ++i) {
    storage::TowerValue v;
    v.tower_id = tower_id;
    v.utc_ns = snap.utc_ns;
    v.level = static_cast<int>(i + 1);
    v.xt_deg = snap.levels[i].xt_deg;
    v.yt_deg = snap.levels[i].yt_deg;
    if (i < snap.at_levels.size()) {
      const auto& d = snap.at_levels[i];
      v.dx_t_m = d.dx_t_m;
      v.dy_t_m = d.dy_t_m;
      v.dn_m = d.dn_m;
      v.de_m = d.de_m;
    }
    rows.push_back(v);
  }
  storage::TowerValue top;
  top.tower_id = tower_id;
  top.utc_ns = snap.utc_ns;
  top.level = 0;
  top.dx_t_m = snap.top.dx_t_m;
  top.dy_t_m = snap.top.dy_t_m;
  top.dn_m = snap.top.dn_m;
  top.de_m = snap.top.de_m;
  rows.push_back(top);
  return rows;
}

}  // namespace plumb::daemon
