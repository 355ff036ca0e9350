// SPDX-License-Identifier: Apache-2.0
// JSON scenario loader for plumbsim (format in sim/README.md); strict about unknown keys.
#include "plumb/sim/scenario_json.hpp"

#include <fmt/format.h>

#include <cmath>
#include <fstream>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <numbers>
#include <sstream>
#include <type_traits>
#include <variant>
#include <vector>

#include "plumb/sim/calibration_rig.hpp"

namespace plumb::sim {
namespace {

using nlohmann::json;

struct Bad {
  std::string message;
};

void check_keys(const json& j, const std::string& where, const std::vector<const char*>& keys) {
  if (!j.is_object()) throw Bad{fmt::format("{}: expected an object", where)};
  for (const auto& [k, v] : j.items()) {
    bool ok = false;
    std::string valid;
    for (const char* key : keys) {
      if (k == key) ok = true;
      valid += (valid.empty() ? "" : ", ") + std::string(key);
    }
    if (!ok) throw Bad{fmt::format("{}: unknown key '{}'; valid: {}", where, k, valid)};
  }
}

template <class T>
void get(const json& j, const char* key, T& out) {
  if (j.contains(key)) out = j.at(key).get<T>();
}

// A key of a JSON object and the variable its value is read into when it is there; no
// variable (monostate) for a key the caller reads itself.
struct Field {
  const char* key;
  std::variant<std::monostate, double*, int*, long*, bool*, std::string*> into;
};

// Checks that `j` (at `where`) is an object with no key beyond those of `fields`, then reads
// each field that is present, in order.
void read_fields(const json& j, const std::string& where, std::initializer_list<Field> fields) {
  std::vector<const char*> keys;
  for (const Field& f : fields) keys.push_back(f.key);
  check_keys(j, where, keys);
  for (const Field& f : fields) {
    std::visit(
        [&](auto into) {
          if constexpr (!std::is_same_v<decltype(into), std::monostate>) get(j, f.key, *into);
        },
        f.into);
  }
}

// The value of `key` when it is one of `names` (else `message`); `out` unchanged when absent.
template <class E>
void pick(const json& j, const char* key, std::initializer_list<std::pair<const char*, E>> names,
          const std::string& message, E& out) {
  if (!j.contains(key)) return;
  const auto t = j.at(key).get<std::string>();
  for (const auto& [name, value] : names) {
    if (t == name) {
      out = value;
      return;
    }
  }
  throw Bad{message};
}

std::vector<ScriptedFault> faults(const json& j, const std::string& where) {
  std::vector<ScriptedFault> out;
  if (!j.is_array()) throw Bad{where + ": expected an array"};
  for (std::size_t i = 0; i < j.size(); ++i) {
    const auto& f = j[i];
    const std::string w = fmt::format("{}[{}]", where, i);
    ScriptedFault sf;
    read_fields(f, w,
                {{"kind", {}},
                 {"start_s", &sf.start_s},
                 {"duration_s", &sf.duration_s},
                 {"start_request", &sf.start_request},
                 {"count", &sf.count}});
    auto kind = parse_fault_kind(f.at("kind").get<std::string>());
    if (!kind) throw Bad{w + ": unknown fault kind " + f.at("kind").dump()};
    sf.kind = *kind;
    out.push_back(sf);
  }
  return out;
}

SensorSpec sensor(const json& j, const std::string& w) {
  check_keys(j, w,
             {"id", "preset", "address", "tilt", "temperature", "mount", "noise_deg", "device_x",
              "device_y", "faults", "random_faults", "late_ms", "disconnect_ms", "turnaround_ms",
              "generic", "jingyan"});
  SensorSpec s;
  s.id = j.at("id").get<std::string>();
  s.preset = j.at("preset").get<std::string>();
  get(j, "address", s.address);
  if (j.contains("tilt")) {
    const auto& t = j.at("tilt");
    auto& st = s.tilt;
    read_fields(t, w + ".tilt",
                {{"x_deg", &st.x_deg},
                 {"y_deg", &st.y_deg},
                 {"drift_x_deg_per_h", &st.drift_x_deg_per_h},
                 {"drift_y_deg_per_h", &st.drift_y_deg_per_h},
                 {"sway_amplitude_deg", &st.sway_amplitude_deg},
                 {"sway_period_s", &st.sway_period_s},
                 {"sway_direction_deg", &st.sway_direction_deg},
                 {"thermal_amplitude_deg", &st.thermal_amplitude_deg},
                 {"thermal_direction_deg", &st.thermal_direction_deg},
                 {"thermal_peak_hour_utc", &st.thermal_peak_hour_utc},
                 {"lean", {}}});
    if (!(s.tilt.sway_period_s > 0)) throw Bad{w + ".tilt.sway_period_s must be > 0"};
    if (t.contains("lean")) {
      const auto& l = t.at("lean");
      if (!l.is_array()) throw Bad{w + ".tilt.lean: expected an array of {t_s, x_deg, y_deg}"};
      for (std::size_t i = 0; i < l.size(); ++i) {
        const std::string lw = fmt::format("{}.tilt.lean[{}]", w, i);
        LeanPoint p;
        read_fields(l[i], lw, {{"t_s", &p.t_s}, {"x_deg", &p.x_deg}, {"y_deg", &p.y_deg}});
        if (!s.tilt.lean.empty() && !(p.t_s > s.tilt.lean.back().t_s)) {
          throw Bad{lw + ".t_s must be later than the point before"};
        }
        s.tilt.lean.push_back(p);
      }
    }
  }
  if (j.contains("temperature")) {
    const auto& t = j.at("temperature");
    read_fields(t, w + ".temperature",
                {{"mean_c", &s.temperature.mean_c}, {"amplitude_c", &s.temperature.amplitude_c}});
  }
  if (j.contains("mount")) {
    const auto& m = j.at("mount");
    auto& sm = s.mount;
    read_fields(m, w + ".mount",
                {{"offset_x_deg", &sm.offset_x_deg},
                 {"offset_y_deg", &sm.offset_y_deg},
                 {"yaw_deg", &sm.yaw_deg},
                 {"temp_coeff_x_deg_per_c", &sm.temp_coeff_x_deg_per_c},
                 {"temp_coeff_y_deg_per_c", &sm.temp_coeff_y_deg_per_c},
                 {"temp_ref_c", &sm.temp_ref_c}});
  }
  if (j.contains("noise_deg")) s.noise_deg = j.at("noise_deg").get<double>();
  get(j, "device_x", s.device_x);
  get(j, "device_y", s.device_y);
  for (const auto* a : {&s.device_x, &s.device_y})
    if (*a != "+X" && *a != "-X" && *a != "+Y" && *a != "-Y")
      throw Bad{w + ": device_x/device_y must be +X, -X, +Y or -Y"};
  if (j.contains("faults")) s.faults = faults(j.at("faults"), w + ".faults");
  if (j.contains("random_faults")) {
    const auto& r = j.at("random_faults");
    check_keys(r, w + ".random_faults", {"probability", "kinds"});
    get(r, "probability", s.random_faults.probability);
    if (r.contains("kinds")) {
      for (const auto& k : r.at("kinds")) {
        auto kind = parse_fault_kind(k.get<std::string>());
        if (!kind) throw Bad{w + ".random_faults: unknown kind " + k.dump()};
        s.random_faults.kinds.push_back(*kind);
      }
    } else {
      s.random_faults.kinds = all_fault_kinds();
    }
  }
  get(j, "late_ms", s.late_ms);
  get(j, "disconnect_ms", s.disconnect_ms);
  if (j.contains("turnaround_ms")) s.turnaround_ms = j.at("turnaround_ms").get<double>();
  if (j.contains("generic")) {
    const auto& g = j.at("generic");
    read_fields(g, w + ".generic",
                {{"function", &s.generic_function},
                 {"start_register", &s.generic_start_register},
                 {"type", &s.generic_type},
                 {"word_order", &s.generic_word_order},
                 {"scale", &s.generic_scale}});
  }
  if (j.contains("jingyan")) {
    const auto& g = j.at("jingyan");
    read_fields(g, w + ".jingyan", {{"mode", &s.jingyan_mode}, {"unit", &s.jingyan_unit}});
    if (s.jingyan_mode < 0 || s.jingyan_mode > 0xFFFF || s.jingyan_unit < 0 ||
        s.jingyan_unit > 0xFFFF)
      throw Bad{w + ".jingyan: mode and unit are register values 0..65535"};
  }
  return s;
}

// A rig position: pitch/roll (beta, gamma, conventions §3) or the platform's axis tilts x/y
// (conventions §4: sin X = -sin beta, sin Y = cos beta sin gamma).
RigPosition rig_position(const json& j, const std::string& w) {
  check_keys(j, w, {"pitch_deg", "roll_deg", "x_deg", "y_deg", "settle_s", "temperature_c"});
  RigPosition p;
  const bool pr = j.contains("pitch_deg") || j.contains("roll_deg");
  const bool xy = j.contains("x_deg") || j.contains("y_deg");
  if (pr && xy) throw Bad{w + ": give pitch_deg/roll_deg or x_deg/y_deg, not both"};
  get(j, "pitch_deg", p.beta_deg);
  get(j, "roll_deg", p.gamma_deg);
  if (xy) {
    constexpr double kRadPerDeg = std::numbers::pi / 180.0;
    double x = 0, y = 0;
    get(j, "x_deg", x);
    get(j, "y_deg", y);
    p.beta_deg = -x;
    const double sg = std::sin(y * kRadPerDeg) / std::cos(p.beta_deg * kRadPerDeg);
    if (!(std::fabs(sg) <= 1)) throw Bad{w + ": x_deg/y_deg is not a platform attitude"};
    p.gamma_deg = std::asin(sg) / kRadPerDeg;
  }
  if (j.contains("settle_s")) p.settle_s = j.at("settle_s").get<double>();
  if (j.contains("temperature_c")) p.temperature_c = j.at("temperature_c").get<double>();
  return p;
}

Neu neu(const json& j, const std::string& w, bool with_id, std::string* id) {
  if (with_id)
    check_keys(j, w, {"id", "n_m", "e_m", "u_m"});
  else
    check_keys(j, w, {"n_m", "e_m", "u_m"});
  if (with_id) *id = j.at("id").get<std::string>();
  Neu p{0, 0, 0};
  get(j, "n_m", p[0]);
  get(j, "e_m", p[1]);
  get(j, "u_m", p[2]);
  return p;
}

CalibrationSpec calibration(const json& j) {
  const std::string w = "calibration";
  check_keys(j, w,
             {"sensor", "advance", "start_s", "move_s", "settle_s", "pointing_s", "hold_s",
              "motion_amplitude_deg", "motion_period_s", "platform_yaw_deg", "home", "positions",
              "prisms", "pivot", "station", "instrument", "gsi"});
  CalibrationSpec c;
  c.sensor = j.at("sensor").get<std::string>();
  if (j.contains("advance")) {
    const auto a = j.at("advance").get<std::string>();
    if (a != "timed" && a != "command") throw Bad{w + ".advance must be timed or command"};
    c.advance = a == "timed" ? RigAdvance::timed : RigAdvance::command;
  }
  get(j, "start_s", c.start_s);
  get(j, "move_s", c.move_s);
  get(j, "settle_s", c.settle_s);
  get(j, "pointing_s", c.pointing_s);
  get(j, "hold_s", c.hold_s);
  get(j, "motion_amplitude_deg", c.motion_amplitude_deg);
  get(j, "motion_period_s", c.motion_period_s);
  get(j, "platform_yaw_deg", c.alpha_deg);
  if (j.contains("home")) c.home = rig_position(j.at("home"), w + ".home");
  const auto& ps = j.at("positions");
  if (!ps.is_array()) throw Bad{w + ".positions: expected an array"};
  for (std::size_t i = 0; i < ps.size(); ++i)
    c.positions.push_back(rig_position(ps[i], fmt::format("{}.positions[{}]", w, i)));
  if (j.contains("prisms")) {
    const auto& pr = j.at("prisms");
    if (!pr.is_array()) throw Bad{w + ".prisms: expected an array"};
    for (std::size_t i = 0; i < pr.size(); ++i) {
      RigPrism p;
      p.p_m = neu(pr[i], fmt::format("{}.prisms[{}]", w, i), true, &p.id);
      c.prisms.push_back(p);
    }
  }
  if (j.contains("pivot")) c.pivot_m = neu(j.at("pivot"), w + ".pivot", false, nullptr);
  if (j.contains("station")) {
    const auto& s = j.at("station");
    read_fields(s, w + ".station",
                {{"distance_m", &c.distance_m},
                 {"azimuth_deg", &c.azimuth_deg},
                 {"pivot_height_m", &c.pivot_height_m},
                 {"omega_deg", &c.omega_deg},
                 {"instrument_height_m", &c.instrument_height_m},
                 {"reflector_height_m", &c.reflector_height_m}});
  }
  if (j.contains("instrument")) {
    const auto& s = j.at("instrument");
    read_fields(s, w + ".instrument",
                {{"angle_sigma_arcsec", &c.angle_sigma_arcsec},
                 {"dist_sigma_mm", &c.dist_sigma_mm},
                 {"dist_sigma_ppm", &c.dist_sigma_ppm},
                 {"index_error_arcsec", &c.index_error_arcsec},
                 {"collimation_arcsec", &c.collimation_arcsec}});
  }
  if (j.contains("gsi")) {
    const auto& g = j.at("gsi");
    int faces = 2;
    read_fields(g, w + ".gsi",
                {{"faces", &faces},
                 {"time_words", {}},
                 {"angle_unit", {}},
                 {"distance_unit", &c.distance_unit},
                 {"code_blocks", &c.code_blocks}});
    if (faces != 1 && faces != 2) throw Bad{w + ".gsi.faces must be 1 or 2"};
    c.face_two = faces == 2;
    pick(g, "time_words",
         {{"none", TimeWords::none}, {"wi19", TimeWords::wi19}, {"wi560", TimeWords::wi560}},
         w + ".gsi.time_words must be none, wi19 or wi560", c.time_words);
    pick(g, "angle_unit",
         {{"gon", GsiAngleUnit::gon}, {"deg", GsiAngleUnit::deg}, {"dms", GsiAngleUnit::dms}},
         w + ".gsi.angle_unit must be gon, deg or dms", c.angle_unit);
  }
  return c;
}

}  // namespace

Result<TowerSpec> parse_scenario(const std::string& text) {
  try {
    const json root = json::parse(text);
    check_keys(root, "scenario", {"seed", "buses", "calibration"});
    TowerSpec t;
    get(root, "seed", t.seed);
    const auto& buses = root.at("buses");
    for (std::size_t i = 0; i < buses.size(); ++i) {
      const auto& b = buses[i];
      const std::string w = fmt::format("buses[{}]", i);
      check_keys(b, w,
                 {"name", "protocol", "baud", "parity", "data_bits", "stop_bits", "byte_timing",
                  "turnaround_ms", "sensors", "faults"});
      BusSpec bus;
      bus.name = fmt::format("bus{}", i);
      get(b, "name", bus.name);
      get(b, "protocol", bus.protocol);
      if (!bus.protocol.empty() && bus.protocol != "modbus-rtu" && bus.protocol != "bcd" &&
          bus.protocol != "canopen" && bus.protocol != "j1939")
        throw Bad{w + ".protocol must be modbus-rtu, bcd, canopen or j1939"};
      get(b, "baud", bus.baud);
      if (b.contains("parity")) {
        const auto p = b.at("parity").get<std::string>();
        if (p != "N" && p != "E" && p != "O") throw Bad{w + ".parity must be N, E or O"};
        bus.parity = p[0];
      }
      get(b, "data_bits", bus.data_bits);
      get(b, "stop_bits", bus.stop_bits);
      get(b, "byte_timing", bus.byte_timing);
      get(b, "turnaround_ms", bus.turnaround_ms);
      if (b.contains("faults")) bus.faults = faults(b.at("faults"), w + ".faults");
      const auto& sensors = b.at("sensors");
      for (std::size_t k = 0; k < sensors.size(); ++k)
        bus.sensors.push_back(sensor(sensors[k], fmt::format("{}.sensors[{}]", w, k)));
      t.buses.push_back(std::move(bus));
    }
    if (root.contains("calibration")) {
      auto c = calibration(root.at("calibration"));
      bool found = false;
      for (const auto& b : t.buses)
        for (const auto& s : b.sensors) found = found || s.id == c.sensor;
      if (!found) throw Bad{"calibration.sensor: no sensor '" + c.sensor + "' in buses"};
      if (auto st = validate(c); !st) throw Bad{st.error().message};
      t.calibration = std::make_shared<const CalibrationSpec>(std::move(c));
    }
    return t;
  } catch (const Bad& e) {
    return fail(Errc::parse_error, e.message);
  } catch (const json::exception& e) {
    return fail(Errc::parse_error, e.what());
  }
}

Result<TowerSpec> load_scenario(const std::string& path) {
  std::ifstream in(path);
  if (!in) return fail(Errc::io_error, fmt::format("{}: cannot open", path));
  std::stringstream ss;
  ss << in.rdbuf();
  auto r = parse_scenario(ss.str());
  if (!r) return fail(Errc::parse_error, fmt::format("{}: {}", path, r.error().message));
  return r;
}

}  // namespace plumb::sim
