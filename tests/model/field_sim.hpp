// SPDX-License-Identifier: Apache-2.0
// A simulated field calibration for the field-session tests: a platform with three prisms
// tilted to N positions, observed by a total station with Gaussian noise (faces I and II), and
// an inclinometer with a known mounting (yaw, offsets: calibration.hpp's model) read at 1 Hz.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "plumb/model/attitude.hpp"
#include "plumb/model/field_session.hpp"
#include "plumb/units.hpp"

namespace plumb::model::testsim {

struct Truth {
  double yaw_deg = 0.0;       // psi, sensor from platform, clockwise
  double offset_x_deg = 0.0;  // k_x (axis-tilt form, added to sin X)
  double offset_y_deg = 0.0;  // k_y
};

struct SimOptions {
  std::size_t positions = 14;
  double distance_m = 10.0;
  double spacing_m = 1.0;
  double station_height_m = -0.4;  // the platform's pivot relative to the instrument (U)
  double tilt_range_deg = 2.0;     // pitch and roll uniform in [-range, range]
  InstrumentPrecision precision{};
  double sensor_noise_deg = 0.003;  // 1-sigma per reading
  std::size_t readings = 60;        // per position, 1 Hz, ending at the mark
  bool faces = true;                // face I and face II
  std::int64_t t0_utc_ns = 1'797'552'000LL * 1'000'000'000LL + 10LL * 3600 * 1'000'000'000LL;
  double position_period_s = 600.0;  // time between positions
  double temp_start_c = 10.0, temp_step_c = 0.0;
};

struct SimSession {
  ObservationFile file;
  std::vector<std::int64_t> marks;
  std::vector<SessionReading> readings;
  std::vector<Attitude> attitudes;  // the truth per position
};

inline std::vector<LayoutPoint> layout(double s) {
  return {{"P1", {0, 0, 0}}, {"P2", {s, 0, 0}}, {"P3", {0, s, 0}}};
}

// Sensor X, Y of an asin-type sensor for the platform attitude: t = R2(psi)(s + k) inverted,
// t = (-sin beta, cos beta sin gamma) (calibration.hpp "Mounting model").
inline void sensor_reading(const Attitude& a, const Truth& tr, double* x_deg, double* y_deg) {
  const double b = units::deg_to_rad(a.beta_deg), g = units::deg_to_rad(a.gamma_deg);
  const double tx = -std::sin(b), ty = std::cos(b) * std::sin(g);
  const double p = units::deg_to_rad(tr.yaw_deg);
  // s + k = R2(-psi) t
  const double sx =
      std::cos(p) * tx + std::sin(p) * ty - std::sin(units::deg_to_rad(tr.offset_x_deg));
  const double sy =
      -std::sin(p) * tx + std::cos(p) * ty - std::sin(units::deg_to_rad(tr.offset_y_deg));
  *x_deg = units::rad_to_deg(std::asin(sx));
  *y_deg = units::rad_to_deg(std::asin(sy));
}

inline SimSession simulate(const Truth& tr, const SimOptions& o, std::mt19937_64& rng) {
  std::normal_distribution<double> n01(0.0, 1.0);
  std::uniform_real_distribution<double> tilt(-o.tilt_range_deg, o.tilt_range_deg);
  SimSession s;
  s.file.format = ObservationFormat::csv;
  s.file.setups = 1;
  s.file.times_in_file = true;
  const auto lay = layout(o.spacing_m);
  const Vec3 origin{o.distance_m * std::cos(0.3), o.distance_m * std::sin(0.3), o.station_height_m};
  std::size_t line = 1;
  const double sa = units::deg_to_rad(units::arcsec_to_deg(o.precision.angle_arcsec));
  for (std::size_t k = 0; k < o.positions; ++k) {
    Attitude a;
    a.alpha_deg = 30.0 + 10.0 * n01(rng);
    a.beta_deg = tilt(rng);
    a.gamma_deg = tilt(rng);
    s.attitudes.push_back(a);
    const std::int64_t tk = o.t0_utc_ns + static_cast<std::int64_t>(k * o.position_period_s * 1e9);
    int shot = 0;
    for (Face face : {Face::one, Face::two}) {
      if (face == Face::two && !o.faces) continue;
      auto obs = simulate_observations(a, origin, lay, 0.0, face);
      if (face == Face::two) std::reverse(obs.begin(), obs.end());
      for (auto& ob : obs) {
        FileObservation f;
        f.line = line++;
        f.point = ob.prism;
        f.hz_deg = units::wrap_360_deg(ob.hz_deg + units::rad_to_deg(sa * n01(rng)));
        f.v_deg = ob.v_deg + units::rad_to_deg(sa * n01(rng));
        const double ss = (o.precision.dist_mm + o.precision.dist_ppm * ob.s_m * 1e-3) * 1e-3;
        f.s_m = ob.s_m + ss * n01(rng);
        f.face = face == Face::two ? 2 : 1;
        f.utc_ns = tk + static_cast<std::int64_t>(shot++) * 20'000'000'000LL;
        s.file.observations.push_back(f);
      }
    }
    const std::int64_t mark = tk + static_cast<std::int64_t>(shot) * 20'000'000'000LL;
    s.marks.push_back(mark);
    double x = 0, y = 0;
    sensor_reading(a, tr, &x, &y);
    for (std::size_t r = 0; r < o.readings; ++r) {
      SessionReading rd;
      rd.utc_ns = mark - static_cast<std::int64_t>(o.readings - 1 - r) * 1'000'000'000LL;
      rd.x_deg = x + o.sensor_noise_deg * n01(rng);
      rd.y_deg = y + o.sensor_noise_deg * n01(rng);
      rd.temperature_c = o.temp_start_c + o.temp_step_c * static_cast<double>(k);
      s.readings.push_back(rd);
    }
  }
  return s;
}

// GSI-16 text of a simulated file: a station block, a date block, then one block per
// pointing (Hz/V in decimal degrees, unit 3; distance in 0.01 mm, unit 8; WI 560 hhmmss when
// `times`). docs/gsi.md.
inline std::string to_gsi16(const ObservationFile& f, bool times) {
  auto word = [](const std::string& head, long long v) {
    char buf[40];
    std::snprintf(buf, sizeof buf, "%s%c%016lld", head.c_str(), v < 0 ? '-' : '+', v < 0 ? -v : v);
    return std::string(buf);
  };
  std::string out = "*110001+000000000000STN1 84..10+0000000000001000 88..10+0000000000001500 \n";
  out += "*561.00+0000000000001812 562.00+0000000000002026 \n";
  int block = 2;
  for (const auto& o : f.observations) {
    char id[16];
    std::snprintf(id, sizeof id, "*11%04d+", block++ % 10000);
    std::string line = id + std::string(16 - std::min<std::size_t>(16, o.point.size()), '0') +
                       o.point.substr(0, 16) + " ";
    line += word("21.003", std::llround(o.hz_deg * 1e5)) + " ";
    line += word("22.003", std::llround(o.v_deg * 1e5)) + " ";
    line += word("31..08", std::llround(o.s_m * 1e5)) + " ";
    if (times && o.utc_ns) {
      const long long sod = (*o.utc_ns / 1'000'000'000LL) % 86400;
      line += word("560.00", (sod / 3600) * 10000 + (sod / 60 % 60) * 100 + sod % 60) + " ";
    }
    out += line + "\n";
  }
  return out;
}

}  // namespace plumb::model::testsim
