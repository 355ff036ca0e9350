// SPDX-License-Identifier: Apache-2.0
// The calibration rig of plumbsim: its forward model against model/'s attitude computation
// (two independent implementations), its GSI-16 job against model/'s parser, its noise,
// timeline, scenario block and the sensor readings it drives.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <numbers>
#include <random>

#include "plumb/model/attitude.hpp"
#include "plumb/model/geometry.hpp"
#include "plumb/model/gsi.hpp"
#include "plumb/model/rigid_fit.hpp"
#include "plumb/sim/calibration_rig.hpp"
#include "plumb/sim/gsi_writer.hpp"
#include "plumb/sim/scenario_json.hpp"
#include "plumb/sim/sim_bus.hpp"

namespace plumb::sim {
namespace {

constexpr double kRad = std::numbers::pi / 180.0;

CalibrationSpec base_spec() {
  CalibrationSpec s;
  s.sensor = "cal1";
  s.positions = {{-1.2, 0.5, {}, {}}};
  s.alpha_deg = 30.0;
  s.omega_deg = 0.0;
  EXPECT_TRUE(validate(s));
  return s;
}

std::vector<model::Observation> to_model(const std::vector<PolarReading>& rs) {
  std::vector<model::Observation> out;
  for (const auto& r : rs) out.push_back({r.prism, r.hz_deg, r.v_deg, r.s_m, {}});
  return out;
}

TEST(RigForwardModel, RotationEqualsModelsEquationOne) {
  for (const auto& [a, b, g] :
       {std::tuple{30.0, -1.2, 0.5}, {-170.0, 4.0, -3.0}, {95.0, 0.0, 7.5}}) {
    const auto r = rig_rotation(a, b, g);
    const auto m = model::rotation_matrix(a, b, g);
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) EXPECT_NEAR(r[i][j], m[i][j], 1e-15) << i << j;
    // conventions §3: beta > 0 lowers the +N_PT end, gamma > 0 raises the +E_PT end.
    EXPECT_NEAR(r[2][0], -std::sin(b * kRad), 1e-15);
    EXPECT_NEAR(r[2][1], std::cos(b * kRad) * std::sin(g * kRad), 1e-15);
  }
}

TEST(RigForwardModel, GeodesyTestVectorTv1) {
  // docs/geodesy.md TV1: P1 at (9.8, 1.7, -0.35), right angle 0.2 m, alpha/beta/gamma 30/-1.2/0.5.
  CalibrationSpec s = base_spec();
  s.pivot_m = Neu{0, 0, 0};
  s.distance_m = std::hypot(9.8, 1.7);
  s.azimuth_deg = std::atan2(1.7, 9.8) / kRad;
  s.pivot_height_m = -0.35;
  const auto rs = observe_position(s, -1.2, 0.5, nullptr);
  ASSERT_EQ(rs.size(), 6u);
  const double hz[] = {9.84113176, 10.23072649, 10.92995574};
  const double z[] = {92.01533623, 91.9543393, 92.01892062};
  const double d[] = {9.952512246, 10.14019569, 9.885319695};
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(rs[i].prism, "P" + std::to_string(i + 1));
    EXPECT_NEAR(rs[i].hz_deg, hz[i], 1e-8);
    EXPECT_NEAR(rs[i].v_deg, z[i], 1e-7);
    EXPECT_NEAR(rs[i].s_m, d[i], 1e-8);
  }
  // Face II in reverse order, as the instrument writes it: Hz + 180, V = 360 - z.
  EXPECT_EQ(rs[3].prism, "P3");
  EXPECT_EQ(rs[3].face, 2);
  EXPECT_NEAR(rs[3].hz_deg, hz[2] + 180.0, 1e-8);
  EXPECT_NEAR(rs[3].v_deg, 360.0 - z[2], 1e-7);
  EXPECT_NEAR(rs[5].s_m, d[0], 1e-8);
}

TEST(RigForwardModel, NoiselessAttitudeRecoveredByModelTo1e9Deg) {
  // The forward model and model/'s three-prism method are independent: a noise-free job
  // must give back the true attitude, whatever the pivot, circle orientation and faces.
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> tilt(-4.0, 4.0), az(-180.0, 180.0);
  for (int trial = 0; trial < 50; ++trial) {
    CalibrationSpec s = base_spec();
    s.alpha_deg = az(rng);
    s.omega_deg = az(rng) + 180.0;
    s.azimuth_deg = az(rng);
    s.distance_m = 4.0 + trial * 0.3;
    s.pivot_height_m = -1.0 + trial * 0.05;
    s.pivot_m = Neu{0.1, 0.07, -0.05};
    s.face_two = trial % 2 == 0;
    const double beta = tilt(rng), gamma = tilt(rng);
    const auto rs = observe_position(s, beta, gamma, nullptr);
    const auto obs = to_model(rs);
    auto reduced = model::reduce_observations(obs);
    ASSERT_TRUE(reduced) << reduced.error().message;
    auto sol = model::solve_attitude(*reduced, s.omega_deg);
    ASSERT_TRUE(sol) << sol.error().message;
    EXPECT_NEAR(sol->attitude.beta_deg, beta, 1e-9);
    EXPECT_NEAR(sol->attitude.gamma_deg, gamma, 1e-9);
    double da = sol->attitude.alpha_deg - s.alpha_deg;
    da -= 360.0 * std::round(da / 360.0);
    EXPECT_NEAR(da, 0.0, 1e-9);
    // Unoriented (omega unknown): pitch and roll do not depend on it (conventions §3).
    auto unoriented = model::solve_attitude(*reduced, std::nullopt);
    ASSERT_TRUE(unoriented);
    EXPECT_NEAR(unoriented->attitude.beta_deg, beta, 1e-9);
    EXPECT_NEAR(unoriented->attitude.gamma_deg, gamma, 1e-9);
  }
}

TEST(RigForwardModel, FourPrismsAndTheLeastSquaresFit) {
  CalibrationSpec s = base_spec();
  s.prisms = {
      {"P1", {0, 0, 0}}, {"P2", {0.3, 0, 0}}, {"P3", {0, 0.25, 0}}, {"P4", {0.3, 0.25, 0.02}}};
  s.pivot_m.reset();
  ASSERT_TRUE(validate(s));
  s.omega_deg = 47.0;
  const auto rs = observe_position(s, 2.1, -1.7, nullptr);
  ASSERT_EQ(rs.size(), 8u);
  auto reduced = model::reduce_observations(to_model(rs));
  ASSERT_TRUE(reduced);
  std::vector<model::LayoutPoint> layout;
  for (const auto& p : s.prisms) layout.push_back({p.id, {p.p_m[0], p.p_m[1], p.p_m[2]}});
  auto fit = model::fit_rigid(*reduced, layout, s.omega_deg);
  ASSERT_TRUE(fit) << fit.error().message;
  EXPECT_NEAR(fit->attitude.beta_deg, 2.1, 1e-9);
  EXPECT_NEAR(fit->attitude.gamma_deg, -1.7, 1e-9);
  EXPECT_NEAR(fit->attitude.alpha_deg, 30.0, 1e-9);
}

TEST(RigForwardModel, PlatformTiltIsTheNominalSensorReading) {
  // conventions §4: a nominally aligned asin sensor reads sin X = -sin beta,
  // sin Y = cos beta sin gamma.
  const PlatformTilt t = platform_tilt(-1.2, 0.5);
  EXPECT_NEAR(std::sin(t.x_deg * kRad), std::sin(1.2 * kRad), 1e-15);
  EXPECT_NEAR(std::sin(t.y_deg * kRad), std::cos(1.2 * kRad) * std::sin(0.5 * kRad), 1e-15);
}

TEST(RigNoise, InstrumentSigmasAndSeeding) {
  CalibrationSpec s = base_spec();
  s.collimation_arcsec = 0;
  const auto clean = observe_position(s, 0.8, -0.6, nullptr);
  std::mt19937_64 rng(99);
  double sum_hz2 = 0, sum_v2 = 0, sum_s2 = 0, sum_sig2 = 0;
  const int n = 4000;
  for (int k = 0; k < n; ++k) {
    const auto noisy = observe_position(s, 0.8, -0.6, &rng);
    for (std::size_t i = 0; i < noisy.size(); ++i) {
      double dhz = noisy[i].hz_deg - clean[i].hz_deg;
      dhz -= 360.0 * std::round(dhz / 360.0);
      sum_hz2 += dhz * dhz;
      sum_v2 += std::pow(noisy[i].v_deg - clean[i].v_deg, 2);
      sum_s2 += std::pow(noisy[i].s_m - clean[i].s_m, 2);
      sum_sig2 += std::pow((2.0 + 2.0 * clean[i].s_m * 1e-3) * 1e-3, 2);
    }
  }
  const double m = n * static_cast<double>(clean.size());
  // 24000 draws: the sample std is within 2 % of sigma at > 4 sigma of its own scatter.
  EXPECT_NEAR(std::sqrt(sum_hz2 / m) * 3600.0, 2.0, 0.04);
  EXPECT_NEAR(std::sqrt(sum_v2 / m) * 3600.0, 2.0, 0.04);
  EXPECT_NEAR(std::sqrt(sum_s2 / m) / std::sqrt(sum_sig2 / m), 1.0, 0.02);

  CalibrationSpec t = base_spec();
  t.positions = {{1, 2, {}, {}}, {-2, 1, {}, {}}};
  const CalibrationRig a(t, 5), b(t, 5), c(t, 6);
  EXPECT_EQ(write_gsi_job(a.job_until(1e9), {}), write_gsi_job(b.job_until(1e9), {}));
  EXPECT_NE(write_gsi_job(a.job_until(1e9), {}), write_gsi_job(c.job_until(1e9), {}));
}

TEST(RigNoise, IndexAndCollimationErrorsCancelInTheFaceMean) {
  CalibrationSpec s = base_spec();
  s.index_error_arcsec = 12.0;
  s.collimation_arcsec = -8.0;
  const auto rs = observe_position(s, 1.5, 2.5, nullptr);
  EXPECT_NEAR(rs[0].v_deg + rs[5].v_deg, 360.0 + 24.0 / 3600.0, 1e-9);  // P1 face I + II
  auto reduced = model::reduce_observations(to_model(rs));
  ASSERT_TRUE(reduced);
  auto sol = model::solve_attitude(*reduced, 0.0);
  ASSERT_TRUE(sol);
  EXPECT_NEAR(sol->attitude.beta_deg, 1.5, 1e-9);
  EXPECT_NEAR(sol->attitude.gamma_deg, 2.5, 1e-9);
}

TEST(RigGsi, WordsAndUnits) {
  EXPECT_EQ(gsi16_word(21, ".324", false, "3545100"), "21.324+0000000003545100 ");
  EXPECT_EQ(gsi16_word(560, "...", false, "143025"), "560...+0000000000143025 ");
  // DMS: rounded to 0.1" before splitting, so 59.96" carries into the minutes, never 60.
  EXPECT_EQ(gsi_angle_digits(10.0 + 30.0 / 60 + 59.96 / 3600, GsiAngleUnit::dms), "1031000");
  EXPECT_EQ(gsi_angle_digits(35.0 + 45.0 / 60 + 10.0 / 3600, GsiAngleUnit::dms), "3545100");
  EXPECT_EQ(gsi_angle_digits(359.99999999, GsiAngleUnit::dms), "0");
  EXPECT_EQ(gsi_angle_digits(359.999999, GsiAngleUnit::deg), "0");
  EXPECT_EQ(gsi_angle_digits(90.0, GsiAngleUnit::gon), "10000000");
  EXPECT_EQ(gsi_length_digits(13.825, 0), "13825");
  EXPECT_EQ(gsi_length_digits(9.95251, 6), "99525");
  EXPECT_EQ(gsi_length_digits(9.952512, 8), "995251");
}

TEST(RigGsi, TimeWords) {
  PolarReading r{"P1", 1, 12.5, 91.0, 10.0, 0};
  r.utc_ns = 1797561225531254398;  // 2026-12-18T02:33:45.53Z
  GsiJobOptions o;
  o.time_words = TimeWords::wi560;
  const std::string j560 = write_gsi_job({r}, o);
  EXPECT_NE(j560.find(" 560...+0000000000023345 561...+0000000000001812 562...+0000000000002026 "),
            std::string::npos)
      << j560;
  o.time_words = TimeWords::wi19;
  const std::string j19 = write_gsi_job({r}, o);
  EXPECT_NE(j19.find(" 19....+0000000012180233 17....+0000000018122026 "), std::string::npos)
      << j19;
}

// Parses a rig job with model/'s importer and returns the attitudes per position.
TEST(RigGsi, JobReadByModelsParserGivesTheTrueAttitude) {
  for (const auto unit : {GsiAngleUnit::dms, GsiAngleUnit::gon, GsiAngleUnit::deg}) {
    for (const int dist_unit : {0, 6, 8}) {
      CalibrationSpec s = base_spec();
      s.positions = {{-1.2, 0.5, {}, {}}, {2.0, -3.0, {}, {}}, {0.4, 2.2, {}, {}}};
      s.angle_sigma_arcsec = 0;
      s.dist_sigma_mm = 0;
      s.dist_sigma_ppm = 0;
      s.angle_unit = unit;
      s.distance_unit = dist_unit;
      s.time_words = TimeWords::wi560;
      s.code_blocks = true;
      s.prisms = {{"P1", {0, 0, 0}}, {"P2", {0.3, 0, 0}}, {"P3", {0, 0.3, 0}}};
      s.pivot_m.reset();
      s.distance_m = 6.0;
      ASSERT_TRUE(validate(s));
      CalibrationRig rig(s, 1);
      rig.start(0, 1797561225000000000);
      const auto pointings = rig.job_until(1e9);
      ASSERT_EQ(pointings.size(), 18u);
      const std::string job = write_gsi_job(pointings, gsi_options_of(s));
      auto gsi = model::parse_gsi(job);
      ASSERT_TRUE(gsi) << gsi.error().message << "\n" << job;
      ASSERT_EQ(gsi->observations.size(), 18u);
      EXPECT_TRUE(gsi->has_time_words);
      EXPECT_EQ(gsi->other_blocks, 1u + 3u);  // station block + one code block per position
      const double angle_res = unit == GsiAngleUnit::dms ? 0.05 / 3600 : 0.5e-5;
      const double dist_res = dist_unit == 0 ? 0.5e-3 : dist_unit == 6 ? 0.5e-4 : 0.5e-5;
      for (std::size_t i = 0; i < pointings.size(); ++i) {
        const auto& o = gsi->observations[i];
        EXPECT_EQ(o.observation.prism, pointings[i].prism);
        EXPECT_EQ(o.face_two, pointings[i].face == 2);
        EXPECT_NEAR(o.observation.hz_deg, pointings[i].hz_deg, angle_res + 1e-12);
        EXPECT_NEAR(o.observation.v_deg, pointings[i].v_deg, angle_res + 1e-12);
        EXPECT_NEAR(o.observation.s_m, pointings[i].s_m, dist_res + 1e-12);
      }
      const auto obs = model::observations_of(*gsi);
      for (std::size_t k = 0; k < 3; ++k) {
        const std::vector<model::Observation> group(obs.begin() + 6 * k, obs.begin() + 6 * k + 6);
        auto reduced = model::reduce_observations(group);
        ASSERT_TRUE(reduced);
        auto sol = model::solve_attitude(*reduced, s.omega_deg);
        ASSERT_TRUE(sol);
        // Rounding only: a 1 mm distance step over 0.3 m is 0.19 deg at most; 0.1" is tiny.
        const double tol = dist_unit == 0 ? 0.3 : dist_unit == 6 ? 0.03 : 0.003;
        EXPECT_NEAR(sol->attitude.beta_deg, s.positions[k].beta_deg, tol);
        EXPECT_NEAR(sol->attitude.gamma_deg, s.positions[k].gamma_deg, tol);
      }
    }
  }
}

TEST(RigTimeline, TimedScheduleMovesSettlesAndObserves) {
  CalibrationSpec s = base_spec();
  s.positions = {{1.0, 0.0, {}, 12.0}, {-1.0, 2.0, 3.0, 14.0}};
  s.home = {0, 0, {}, 10.0};
  s.start_s = 1;
  s.move_s = 2;
  s.settle_s = 4;
  s.pointing_s = 0.5;
  s.hold_s = 1;
  CalibrationRig rig(s, 3);
  const auto a = rig.schedule(0), b = rig.schedule(1);
  EXPECT_DOUBLE_EQ(a.move_start_s, 1);
  EXPECT_DOUBLE_EQ(a.settled_s, 3);
  EXPECT_DOUBLE_EQ(a.observe_start_s, 7);
  EXPECT_DOUBLE_EQ(a.observed_s, 10);  // six pointings of 0.5 s
  EXPECT_DOUBLE_EQ(b.move_start_s, 11);
  EXPECT_DOUBLE_EQ(b.observe_start_s, 16);  // the position's own settle_s (3 s)
  EXPECT_DOUBLE_EQ(b.observed_s, 19);
  EXPECT_EQ(rig.state_at(0.5).position, 0);
  EXPECT_NEAR(rig.state_at(0.5).x_deg, 0.0, 1e-15);
  EXPECT_TRUE(rig.state_at(2.0).moving);
  const auto settled = rig.state_at(5.0);
  EXPECT_FALSE(settled.moving);
  EXPECT_EQ(settled.position, 1);
  EXPECT_NEAR(settled.x_deg, -1.0, 1e-12);  // X_P = -beta
  EXPECT_EQ(settled.temperature_c, 12.0);
  EXPECT_NEAR(*rig.state_at(12.0).temperature_c, 13.0, 1e-12);  // halfway through the move
  EXPECT_EQ(rig.job_until(9.9).size(), 0u);
  EXPECT_EQ(rig.job_until(10.0).size(), 6u);
  const auto ev = rig.events_until(1e9);
  std::vector<std::string> kinds;
  for (const auto& e : ev) kinds.push_back(e.kind + std::to_string(e.position));
  EXPECT_EQ(kinds, (std::vector<std::string>{"moving1", "settled1", "observed1", "moving2",
                                             "settled2", "observed2", "done2"}));
}

TEST(RigTimeline, CommandModeWaitsForEachNext) {
  CalibrationSpec s = base_spec();
  s.advance = RigAdvance::command;
  s.positions = {{1.0, 0.0, {}, {}}, {-1.0, 2.0, {}, {}}};
  s.move_s = 1;
  s.settle_s = 1;
  s.pointing_s = 1;
  CalibrationRig rig(s, 3);
  EXPECT_TRUE(std::isnan(rig.schedule(0).move_start_s));
  EXPECT_EQ(rig.state_at(100).position, 0);  // nothing happens without a command
  EXPECT_EQ(rig.advance(5.0), 1);
  EXPECT_DOUBLE_EQ(rig.schedule(0).observed_s, 13.0);
  EXPECT_EQ(rig.state_at(100).position, 1);  // holds position 1 until told
  EXPECT_EQ(rig.advance(8.0), 2);            // too early: starts when the pointings end
  EXPECT_DOUBLE_EQ(rig.schedule(1).move_start_s, 13.0);
  EXPECT_EQ(rig.advance(50.0), 0);
}

TEST(RigScenario, BlockParsesAndDrivesTheSensor) {
  const std::string text = R"({
    "seed": 4,
    "buses": [{"name": "bus0", "sensors": [{"id": "cal1", "preset": "jingyan-tll90s",
       "mount": {"offset_x_deg": 0.2, "offset_y_deg": -0.1, "yaw_deg": 2.0,
                 "temp_coeff_x_deg_per_c": 0.01, "temp_ref_c": 20}}]}],
    "calibration": {"sensor": "cal1", "advance": "timed", "start_s": 0, "move_s": 0,
      "settle_s": 100, "platform_yaw_deg": 12,
      "station": {"distance_m": 8, "omega_deg": 33},
      "gsi": {"faces": 1, "time_words": "wi19", "angle_unit": "gon", "distance_unit": 8},
      "positions": [{"x_deg": 1.5, "y_deg": -0.8, "temperature_c": 25}]}
  })";
  auto tower = parse_scenario(text);
  ASSERT_TRUE(tower) << tower.error().message;
  ASSERT_TRUE(tower->calibration);
  const auto& c = *tower->calibration;
  EXPECT_EQ(c.prisms.size(), 3u);  // default layout
  EXPECT_FALSE(c.face_two);
  EXPECT_EQ(c.time_words, TimeWords::wi19);
  EXPECT_EQ(c.angle_unit, GsiAngleUnit::gon);
  EXPECT_DOUBLE_EQ(c.omega_deg, 33);
  const PlatformTilt t = platform_tilt(c.positions[0].beta_deg, c.positions[0].gamma_deg);
  EXPECT_NEAR(t.x_deg, 1.5, 1e-12);
  EXPECT_NEAR(t.y_deg, -0.8, 1e-12);

  auto sim = SimTower::create(*tower, "");
  ASSERT_TRUE(sim) << sim.error().message;
  ASSERT_NE((*sim)->rig(), nullptr);
  (*sim)->start();
  const Truth tr = (*sim)->buses()[0]->truth(0, utc_ns() + 1'000'000'000);
  (*sim)->stop();
  // The platform replaces the tower: R2(-psi) [sin X_P, sin Y_P] + sin(offset), then the
  // temperature drift 0.01 deg/degC * (25 - 20).
  const double psi = 2.0 * kRad, vx = std::sin(1.5 * kRad), vy = std::sin(-0.8 * kRad);
  EXPECT_NEAR(tr.xt_deg, 1.5, 1e-12);
  EXPECT_DOUBLE_EQ(tr.temperature_c, 25.0);
  EXPECT_NEAR(
      tr.sx_deg,
      std::asin(std::cos(psi) * vx + std::sin(psi) * vy + std::sin(0.2 * kRad)) / kRad + 0.05,
      1e-12);
  EXPECT_NEAR(tr.sy_deg,
              std::asin(-std::sin(psi) * vx + std::cos(psi) * vy - std::sin(0.1 * kRad)) / kRad,
              1e-12);

  // The truth file states the k and psi a calibration should find (calibration.hpp).
  const auto j = nlohmann::json::parse(rig_truth_json(*(*sim)->rig(), tower->buses[0].sensors[0]));
  EXPECT_DOUBLE_EQ(j["expected"]["yaw_deg"].get<double>(), 2.0);
  EXPECT_DOUBLE_EQ(j["expected"]["offset_x_deg"].get<double>(), -0.2);
  EXPECT_DOUBLE_EQ(j["expected"]["offset_pitch_deg"].get<double>(), 0.2);
  EXPECT_DOUBLE_EQ(j["expected"]["offset_roll_deg"].get<double>(), 0.1);
  EXPECT_NEAR(j["positions"][0]["x_deg"].get<double>(), 1.5, 1e-12);
  EXPECT_TRUE(j["positions"][0].contains("observed_utc"));
}

TEST(RigScenario, ErrorsNameTheirPlace) {
  auto with = [](const std::string& cal) {
    return parse_scenario(R"({"buses": [{"sensors": [{"id": "cal1", "preset": "jingyan-tll90s"}]}],
                              "calibration": )" +
                          cal + "}");
  };
  auto r = with(R"({"sensor": "nope", "positions": [{"pitch_deg": 1}]})");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("no sensor 'nope'"), std::string::npos);
  r = with(R"({"sensor": "cal1", "positions": [{"pitch_deg": 1, "x_deg": 2}]})");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("calibration.positions[0]"), std::string::npos);
  r = with(R"({"sensor": "cal1", "positions": [{"pich_deg": 1}]})");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("unknown key 'pich_deg'"), std::string::npos);
  r = with(R"({"sensor": "cal1", "positions": []})");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("no positions"), std::string::npos);
  r = with(R"({"sensor": "cal1", "positions": [{}], "gsi": {"time_words": "wi18"}})");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("time_words"), std::string::npos);
  r = with(
      R"({"sensor": "cal1", "positions": [{}], "prisms": [{"id": "P1"}, {"id": "P1"}, {"id": "P3"}]})");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("twice"), std::string::npos);
}

TEST(RigScenario, ShippedCalibrationScenarioLoads) {
  auto t = load_scenario(std::string(PLUMB_SOURCE_DIR) + "/sim/scenarios/calib14.json");
  ASSERT_TRUE(t) << t.error().message;
  ASSERT_TRUE(t->calibration);
  EXPECT_EQ(t->calibration->positions.size(), 14u);
}

}  // namespace
}  // namespace plumb::sim
