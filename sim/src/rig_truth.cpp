// SPDX-License-Identifier: Apache-2.0
// The calibration rig's truth file (calibration_rig.hpp, sim/README.md "Truth file").
#include <cmath>
#include <cstdio>
#include <ctime>
#include <nlohmann/json.hpp>
#include <string>

#include "plumb/sim/calibration_rig.hpp"
#include "plumb/sim/scenario.hpp"
#include "plumb/time_text.hpp"

namespace plumb::sim {
namespace {

std::string iso(std::int64_t utc_ns) { return plumb::format_rfc3339_utc_ms(utc_ns); }

const char* name(TimeWords t) {
  return t == TimeWords::wi19 ? "wi19" : t == TimeWords::wi560 ? "wi560" : "none";
}

}  // namespace

std::string rig_truth_json(const CalibrationRig& rig, const SensorSpec& sensor) {
  using nlohmann::json;
  const CalibrationSpec& c = rig.spec();
  const Mounting& m = sensor.mount;
  json j;
  j["sensor"] = sensor.id;
  j["mount"] = {{"yaw_deg", m.yaw_deg},
                {"offset_x_deg", m.offset_x_deg},
                {"offset_y_deg", m.offset_y_deg},
                {"temp_coeff_x_deg_per_c", m.temp_coeff_x_deg_per_c},
                {"temp_coeff_y_deg_per_c", m.temp_coeff_y_deg_per_c},
                {"temp_ref_c", m.temp_ref_c}};
  // The sensor reads [sin X, sin Y] = R2(-psi) [sin X_P, sin Y_P] + sin(offset) (scenario.hpp),
  // so the mounting model t = R2(psi) (s + sin k) of model/calibration.hpp has k = -offset,
  // and k_beta = -k_x, k_gamma = k_y.
  j["expected"] = {{"yaw_deg", m.yaw_deg},
                   {"offset_x_deg", -m.offset_x_deg},
                   {"offset_y_deg", -m.offset_y_deg},
                   {"offset_pitch_deg", m.offset_x_deg},
                   {"offset_roll_deg", -m.offset_y_deg}};
  j["platform_yaw_deg"] = c.alpha_deg;
  j["station"] = {{"distance_m", c.distance_m},
                  {"azimuth_deg", c.azimuth_deg},
                  {"pivot_height_m", c.pivot_height_m},
                  {"omega_deg", c.omega_deg},
                  {"instrument_height_m", c.instrument_height_m},
                  {"reflector_height_m", c.reflector_height_m}};
  j["instrument"] = {{"angle_sigma_arcsec", c.angle_sigma_arcsec},
                     {"dist_sigma_mm", c.dist_sigma_mm},
                     {"dist_sigma_ppm", c.dist_sigma_ppm},
                     {"index_error_arcsec", c.index_error_arcsec},
                     {"collimation_arcsec", c.collimation_arcsec}};
  j["gsi"] = {{"faces", c.face_two ? 2 : 1}, {"time_words", name(c.time_words)}};
  json prisms = json::array();
  for (const auto& p : c.prisms)
    prisms.push_back({{"id", p.id}, {"n_m", p.p_m[0]}, {"e_m", p.p_m[1]}, {"u_m", p.p_m[2]}});
  j["prisms"] = prisms;
  const Neu pv = c.pivot_m.value_or(Neu{0, 0, 0});
  j["pivot"] = {{"n_m", pv[0]}, {"e_m", pv[1]}, {"u_m", pv[2]}};
  json positions = json::array();
  for (std::size_t k = 0; k < c.positions.size(); ++k) {
    const RigPosition& p = c.positions[k];
    const PlatformTilt t = platform_tilt(p.beta_deg, p.gamma_deg);
    const PlatformOverride o{t.x_deg, t.y_deg, p.temperature_c};
    const Truth tr = truth_at(sensor, 0, 0.0, &o);
    json e{{"position", k + 1},        {"alpha_deg", c.alpha_deg}, {"beta_deg", p.beta_deg},
           {"gamma_deg", p.gamma_deg}, {"x_deg", t.x_deg},         {"y_deg", t.y_deg},
           {"sx_deg", tr.sx_deg},      {"sy_deg", tr.sy_deg}};
    if (p.temperature_c) e["temperature_c"] = *p.temperature_c;
    const auto s = rig.schedule(k);
    auto put = [&](const char* key, double t_s) {
      if (!std::isnan(t_s)) e[key] = iso(rig.utc_of_t_s(t_s));
    };
    put("move_start_utc", s.move_start_s);
    put("settled_utc", s.settled_s);
    put("observe_start_utc", s.observe_start_s);
    put("observed_utc", s.observed_s);
    positions.push_back(e);
  }
  j["positions"] = positions;
  return j.dump(2) + "\n";
}

}  // namespace plumb::sim
