// SPDX-License-Identifier: Apache-2.0
// Temperature compensation of the zero offsets (apply.hpp step 1b, docs/conventions.md §6
// "Temperature"): X' = X - c_x (T - T_ref) on the mapped sensor axes, before the calibration.
#include <gtest/gtest.h>

#include <cmath>
#include <optional>

#include "plumb/model/apply.hpp"

namespace plumb::model {
namespace {

SensorSetup with_coefficients(double cx, double cy, double ref_c) {
  SensorSetup s;
  s.calibration.model = CalibrationModelKind::additive;
  s.temperature = TemperatureCompensation{cx, cy, ref_c};
  return s;
}

// No calibration, no yaw: the corrected axis tilts equal the compensated sensor axes
// (asin type: X_T = asin(u_T,x) = X'). By hand: X' = 0.3 - 0.002 * (35 - 20) = 0.27,
// Y' = -0.7 - (-0.001) * 15 = -0.685.
TEST(ApplyTemperature, HandComputedCompensation) {
  const auto plan = ApplyPlan::make(with_coefficients(0.002, -0.001, 20.0));
  ASSERT_TRUE(plan) << plan.error().message;
  EXPECT_TRUE(plan->temperature_compensated());
  const TowerTilt t = plan->apply(0.3, -0.7, 35.0);
  ASSERT_EQ(t.status, ApplyStatus::ok);
  EXPECT_FALSE(t.temperature_missing);
  EXPECT_NEAR(t.sx_deg, 0.27, 1e-12);
  EXPECT_NEAR(t.sy_deg, -0.685, 1e-12);
  EXPECT_NEAR(t.xt_deg, 0.27, 1e-12);
  EXPECT_NEAR(t.yt_deg, -0.685, 1e-12);
  // Below the reference temperature the correction changes sign: 0.3 - 0.002 * (-10) = 0.32.
  const TowerTilt cold = plan->apply(0.3, -0.7, 10.0);
  EXPECT_NEAR(cold.sx_deg, 0.32, 1e-12);
  EXPECT_NEAR(cold.sy_deg, -0.71, 1e-12);
  // At the reference temperature nothing changes.
  const TowerTilt ref = plan->apply(0.3, -0.7, 20.0);
  EXPECT_DOUBLE_EQ(ref.sx_deg, 0.3);
  EXPECT_DOUBLE_EQ(ref.sy_deg, -0.7);
  EXPECT_DOUBLE_EQ(compensate_temperature(0.3, 0.002, 35.0, 20.0), 0.3 - 0.002 * 15.0);
}

// The coefficients belong to the mapped sensor axes (conventions.md §4), not the device's:
// X = -dev_y, Y = +dev_x; device (0.1, 0.2) -> X = -0.2, Y = 0.1; at 25 C with c_x = 0.004,
// c_y = 0.002, T_ref = 20: X' = -0.2 - 0.02 = -0.22, Y' = 0.1 - 0.01 = 0.09.
TEST(ApplyTemperature, OnTheMappedAxes) {
  auto s = with_coefficients(0.004, 0.002, 20.0);
  s.mapping.x = {DeviceAxis::y, true};
  s.mapping.y = {DeviceAxis::x, false};
  const auto plan = ApplyPlan::make(s);
  ASSERT_TRUE(plan);
  const TowerTilt t = plan->apply(0.1, 0.2, 25.0);
  EXPECT_NEAR(t.sx_deg, -0.22, 1e-12);
  EXPECT_NEAR(t.sy_deg, 0.09, 1e-12);
}

// Before the calibration: with the mounting model (yaw psi = 30 deg) a drift of the sensor's
// X is rotated with the reading, R2(30) (a, 0) = a (cos 30, sin 30). A level sensor (0, 0) at
// 30 C with c_x = 0.01, T_ref = 20 has X' = -0.1, a = sin(-0.1 deg), so Y_T = -0.05 deg too;
// compensating in the tower frame after the calibration would have moved X_T only.
TEST(ApplyTemperature, BeforeTheCalibration) {
  auto s = with_coefficients(0.01, 0.0, 20.0);
  s.calibration.model = CalibrationModelKind::mounting;
  s.calibration.yaw_deg = 30.0;
  const auto plan = ApplyPlan::make(s);
  ASSERT_TRUE(plan) << plan.error().message;
  const TowerTilt t = plan->apply(0.0, 0.0, 30.0);
  const double a = std::sin(-0.1 * M_PI / 180.0);
  EXPECT_NEAR(t.xt_deg, std::asin(a * std::cos(M_PI / 6)) * 180.0 / M_PI, 1e-12);
  EXPECT_NEAR(t.yt_deg, std::asin(a * std::sin(M_PI / 6)) * 180.0 / M_PI, 1e-12);
  EXPECT_NEAR(t.yt_deg, -0.05, 1e-6);  // -0.1 * sin 30
  // With an additive correction the compensated reading is what the correction is added to:
  // X' = 0 - 0.01 * 10 = -0.1 -> beta_m = 0.1, beta = 0.1 + 0.05 = 0.15 -> X_T = -0.15.
  auto add = with_coefficients(0.01, 0.0, 20.0);
  add.calibration.pitch_correction_deg = 0.05;
  const auto pa = ApplyPlan::make(add);
  ASSERT_TRUE(pa);
  EXPECT_NEAR(pa->apply(0.0, 0.0, 30.0).xt_deg, -0.15, 1e-12);
}

TEST(ApplyTemperature, AReadingWithoutTemperatureIsCorrectedWithoutItAndSaysSo) {
  const auto plan = ApplyPlan::make(with_coefficients(0.002, -0.001, 20.0));
  ASSERT_TRUE(plan);
  for (const std::optional<double> temp : {std::optional<double>{}, std::optional<double>{NAN}}) {
    const TowerTilt t = plan->apply(0.3, -0.7, temp);
    EXPECT_EQ(t.status, ApplyStatus::ok);
    EXPECT_TRUE(t.temperature_missing);
    EXPECT_DOUBLE_EQ(t.sx_deg, 0.3);
    EXPECT_DOUBLE_EQ(t.sy_deg, -0.7);
  }
  // Without coefficients a temperature changes nothing and nothing is missing.
  SensorSetup none;
  const auto p0 = ApplyPlan::make(none);
  ASSERT_TRUE(p0);
  EXPECT_FALSE(p0->temperature_compensated());
  const TowerTilt t0 = p0->apply(0.3, -0.7, 45.0);
  EXPECT_FALSE(t0.temperature_missing);
  EXPECT_DOUBLE_EQ(t0.sx_deg, 0.3);
  EXPECT_FALSE(p0->apply(0.3, -0.7, std::nullopt).temperature_missing);
}

TEST(ApplyTemperature, ImplausibleCoefficientsAreRefused) {
  EXPECT_FALSE(ApplyPlan::make(with_coefficients(0.2, 0.0, 20.0)));
  EXPECT_FALSE(ApplyPlan::make(with_coefficients(0.0, -0.11, 20.0)));
  EXPECT_FALSE(ApplyPlan::make(with_coefficients(NAN, 0.0, 20.0)));
  EXPECT_FALSE(ApplyPlan::make(with_coefficients(0.0, 0.0, INFINITY)));
  EXPECT_TRUE(ApplyPlan::make(with_coefficients(0.1, -0.1, -40.0)));
}

}  // namespace
}  // namespace plumb::model
