// SPDX-License-Identifier: Apache-2.0
// Tests of the reading pipeline: a hand-computed corrected reading, bad readings, tower values.
#include "plumb/daemon/pipeline.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "two_level_config.hpp"

namespace {

using plumb::daemon::ActiveCalibration;
using plumb::daemon::Pipeline;
using plumb::daemon::test::reading;

const std::string kConfig = plumb::daemon::test::config_text("", "");

plumb::config::Config config() {
  auto c = plumb::config::parse(kConfig, "t.toml");
  EXPECT_TRUE(c) << c.error().message();
  return *c;
}

TEST(Pipeline, HandComputedCorrectedReading) {
  // Additive calibration: pitch +0.1 deg, roll -0.2 deg (added, conventions.md §6).
  ActiveCalibration cal;
  cal.id = 7;
  cal.calibration.id = "7";
  cal.calibration.model = plumb::model::CalibrationModelKind::additive;
  cal.calibration.pitch_correction_deg = 0.1;
  cal.calibration.roll_correction_deg = -0.2;
  auto p = Pipeline::create(config(), {{"s1", cal}});
  ASSERT_TRUE(p) << p.error().message;

  // Device (0.5, -0.3) -> X = 0.3, Y = 0.5 (mapping). By hand (python, not this code):
  // beta_m = asin(-sin X) = -0.3, gamma_m = asin(sin Y / cos beta_m) = 0.500006854;
  // beta = -0.2, gamma = 0.300006854; u_P = (-sin b, cos b sin g, cos b cos g);
  // yaw 90: u_T = (-u_P,y, u_P,x) -> X_T = -0.300005026, Y_T = 0.2, tilt 0.360560324,
  // slope t_T = (0.005236155, -0.003490721), lean 326.310308 deg from x_T, azimuth 356.310308.
  auto s = p->process(reading("s1", 0.5, -0.3, 1'000));
  ASSERT_TRUE(s.corrected.has_value());
  EXPECT_NEAR(s.corrected->xt_deg, -0.300005026, 1e-8);
  EXPECT_NEAR(s.corrected->yt_deg, 0.200000000, 1e-8);
  EXPECT_NEAR(s.corrected->tilt_deg, 0.360560324, 1e-8);
  EXPECT_NEAR(s.corrected->lean_azimuth_deg, 356.310308399, 1e-7);
  EXPECT_EQ(s.corrected->calibration_id, 7);
  EXPECT_DOUBLE_EQ(s.x_deg, 0.5);  // raw values are kept as read
  EXPECT_DOUBLE_EQ(s.y_deg, -0.3);
}

TEST(Pipeline, BadReadingsAreStoredRawOnly) {
  auto p = Pipeline::create(config(), {});
  ASSERT_TRUE(p);
  auto r = reading("s2", 0.1, 0.2, 1);
  r.quality = plumb::kQualityJump;
  auto s = p->process(r);
  EXPECT_FALSE(s.corrected.has_value());
  EXPECT_EQ(s.quality, plumb::kQualityJump);
  // No up vector (sin^2 X + sin^2 Y > 1): flagged out of range, not corrected.
  auto bad = p->process(reading("s2", 80.0, 80.0, 2));
  EXPECT_FALSE(bad.corrected.has_value());
  EXPECT_NE(bad.quality & plumb::kQualityOutOfRange, 0u);
  // Uncalibrated sensors still get the nominal tower-frame tilt with calibration id 0.
  auto ok = p->process(reading("s2", 0.1, 0.2, 3));
  ASSERT_TRUE(ok.corrected.has_value());
  EXPECT_EQ(ok.corrected->calibration_id, 0);
  EXPECT_NEAR(ok.corrected->xt_deg, 0.1, 1e-9);
  EXPECT_NEAR(ok.corrected->yt_deg, 0.2, 1e-9);
}

TEST(Pipeline, TowerValuesNeedEveryLevelFresh) {
  auto p = Pipeline::create(config(), {});
  ASSERT_TRUE(p);
  const std::int64_t s = 1'000'000'000;
  (void)p->process(reading("s2", -0.01, 0.0, 1 * s));
  EXPECT_FALSE(
      p->tower(plumb::mono_time(2 * s), plumb::Nanos(5 * s)).has_value());  // L1 has no reading yet
  (void)p->process(reading("s1", 0.0, 0.0, 2 * s));
  auto snap = p->tower(plumb::mono_time(3 * s), plumb::Nanos(5 * s));
  ASSERT_TRUE(snap.has_value());
  ASSERT_EQ(snap->levels.size(), 2u);
  EXPECT_FALSE(snap->bracket_offset_known);
  // L2 reads X_T = -0.01 deg (x_T end down): the tower leans towards +x_T by tan(0.01 deg)
  // per metre between 20 and 40 m (trapezoid) and above: top = 0.5*20*t + 10*t.
  const double t = std::tan(0.01 * M_PI / 180.0);
  EXPECT_NEAR(snap->top.dx_t_m, 0.5 * 20.0 * t + 10.0 * t, 1e-9);
  EXPECT_NEAR(snap->top.dy_t_m, 0.0, 1e-12);
  const auto rows = p->tower_rows(*snap);
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[0].level, 1);
  EXPECT_EQ(rows[2].level, 0);
  EXPECT_NEAR(rows[2].dn_m, snap->top.dx_t_m * std::cos(30.0 * M_PI / 180.0), 1e-12);
  // A stale level removes the tower value rather than integrating a gap.
  EXPECT_FALSE(p->tower(plumb::mono_time(20 * s), plumb::Nanos(5 * s)).has_value());
}

TEST(Pipeline, StoredCalibrationConversion) {
  plumb::storage::Calibration c;
  c.id = 3;
  c.sensor_id = "s1";
  c.model = "mounting";
  c.parameters = {{"yaw_deg", 1.5, 0.1}, {"offset_x_deg", 0.2, 0.01}, {"offset_y_deg", -0.1, 0.01}};
  auto a = plumb::daemon::from_stored(c);
  ASSERT_TRUE(a) << a.error().message;
  EXPECT_EQ(a->id, 3);
  EXPECT_EQ(a->calibration.model, plumb::model::CalibrationModelKind::mounting);
  EXPECT_DOUBLE_EQ(a->calibration.yaw_deg, 1.5);
  c.parameters.pop_back();
  EXPECT_FALSE(plumb::daemon::from_stored(c));
  c.model = "quadratic";
  EXPECT_FALSE(plumb::daemon::from_stored(c));
  auto p = Pipeline::create(config(), {});
  ASSERT_TRUE(p);
  EXPECT_TRUE(p->set_calibration(
      "s1", *plumb::daemon::from_stored(
                {3,
                 "s1",
                 "additive",
                 {{"pitch_correction_deg", 0.1, 0.0}, {"roll_correction_deg", 0.0, 0.0}},
                 "",
                 "",
                 0})));
  EXPECT_EQ(p->calibration_id("s1"), 3);
  EXPECT_FALSE(p->set_calibration("nope", ActiveCalibration{}));
}

// Temperature compensation before the calibration (conventions.md §6 "Temperature"): s2 is
// mapped straight, yaw 0, uncalibrated, so X_T = X' = X - c_x (T - T_ref). Its JingYan map gets
// a temperature register by option, as a generic register map would.
TEST(Pipeline, TemperatureCompensationAndTheFlagWithoutTemperature) {
  const std::string text = plumb::daemon::test::config_text(
      "",
      "temp_coeff_x_deg_per_c = 0.002\ntemp_coeff_y_deg_per_c = -0.001\ntemp_ref_c = 20\n"
      "[sensor.options]\ntemperature_register_offset = 4\n");
  auto c = plumb::config::parse(text, "t.toml");
  ASSERT_TRUE(c) << c.error().message();
  auto p = Pipeline::create(*c, {});
  ASSERT_TRUE(p) << p.error().message;
  auto r = reading("s2", 0.3, -0.7, 1);
  r.temperature_c = 35.0;  // 15 C above the reference: X' = 0.27, Y' = -0.685
  const auto s = p->process(r);
  ASSERT_TRUE(s.corrected.has_value());
  EXPECT_NEAR(s.corrected->xt_deg, 0.27, 1e-9);
  EXPECT_NEAR(s.corrected->yt_deg, -0.685, 1e-9);
  EXPECT_EQ(s.quality & plumb::kQualityNoTemperature, 0u);
  EXPECT_DOUBLE_EQ(s.x_deg, 0.3);  // the raw value is stored as read
  ASSERT_TRUE(s.temperature_c.has_value());
  EXPECT_DOUBLE_EQ(*s.temperature_c, 35.0);
  // Without a temperature: corrected without compensation, flagged, still good data.
  const auto n = p->process(reading("s2", 0.3, -0.7, 2));
  ASSERT_TRUE(n.corrected.has_value());
  EXPECT_NEAR(n.corrected->xt_deg, 0.3, 1e-9);
  EXPECT_NE(n.quality & plumb::kQualityNoTemperature, 0u);
  EXPECT_EQ(n.quality & plumb::kQualityBadMask, 0u);
  // s1 has no coefficients: its temperature changes nothing and nothing is flagged.
  auto r1 = reading("s1", 0.0, 0.0, 3);
  r1.temperature_c = 50.0;
  const auto s1 = p->process(r1);
  ASSERT_TRUE(s1.corrected.has_value());
  EXPECT_NEAR(s1.corrected->xt_deg, 0.0, 1e-12);
  EXPECT_EQ(s1.quality & plumb::kQualityNoTemperature, 0u);
}

}  // namespace
