// SPDX-License-Identifier: Apache-2.0
// Applying a calibration: hand-computed vectors for both sensor types and several axis
// mappings, and the sign conventions of docs/conventions.md §4-§6 spelled out.
#include <gtest/gtest.h>

#include <cmath>

#include "plumb/model/apply.hpp"

namespace plumb::model {
namespace {

// Each expected value below was computed with tests/model/apply_vectors_reference.py, written from
// docs/conventions.md §4-§6 and docs/geodesy.md "Applying a calibration" (not from apply.cpp):
//   mapping: X = sign * device[src], Y likewise;
//   asin: u_S = (sin X, sin Y, sqrt(1 - sin^2 X - sin^2 Y)); atan: (tan X, tan Y, 1)/norm;
//   additive: beta_m = -asin(u_x), gamma_m = asin(u_y / cos beta_m), beta = beta_m + k_beta,
//     gamma = gamma_m + k_gamma, u_P,h = (-sin beta, cos beta sin gamma);
//   mounting: u_P,h = R2(psi) (u_S,h + (sin k_x, sin k_y));
//   tower: u_T,h = R2(platform yaw + bracket yaw) (u_P,h + (sin b_x, sin b_y));
//   X_T = asin(u_T,x), Y_T = asin(u_T,y), tau = acos(u_T,z), t = -(u_T,h)/u_T,z,
//   lean dir = atan2(t_y, t_x) mod 360, lean azimuth = (A_T + dir) mod 360, t_NE = R2(A_T) t.
// Its intermediate values are kept in the comment before each vector.
struct Vector {
  const char* name;
  SensorType type;
  AxisMapping mapping;
  CalibrationModelKind model;
  double c0, c1, c2;  // additive: k_beta, k_gamma, -; mounting: psi, k_x, k_y (deg)
  double platform_yaw_deg;
  bool bracket_known;
  double bx_deg, by_deg, byaw_deg;
  double tower_az_deg;
  double dev_x_deg, dev_y_deg;
  double sx, sy, xt, yt, tau, lean_dir, lean_az, tx, ty, tn, te;
};

// clang-format off
const Vector kVectors[] = {
// asin_identity_additive: asin, X=+x Y=+y, device=(1.0, 0.5) -> X=1.0, Y=0.5
//   u_S=(0.017452406437, 0.008726535498, 0.999809612420); additive (0.0978, -0.2199); beta_m=-1.000000000 gamma_m=0.500076166 beta=-0.902200000 gamma=0.280176166
//   platform yaw 0.0, bracket None, u_T,h=(0.015745709807, 0.004889370876), A_T=0.0
{"asin_identity_additive", SensorType::asin_type, {{DeviceAxis::x, false}, {DeviceAxis::y, false}},
 CalibrationModelKind::additive, 0.0978, -0.2199, 0.0, 0.0, false, 0.0, 0.0, 0.0, 0.0, 1.0, 0.5,
 1.0, 0.5, 0.9022000000, 0.2801414319, 0.9446994421, 197.25065721, 197.25065721, -1.574785034754e-02, -4.890035558558e-03, -1.574785034754e-02, -4.890035558558e-03},
// asin_rot90_mounting: asin, X=-y Y=+x, device=(0.8, -1.3) -> X=1.3, Y=0.8
//   u_S=(0.022687333573, 0.013962180339, 0.999645108234); mounting (-1.4071, -0.0606, -0.1984); u_P,h=R2(-1.4071)(u_S,h+sin k)=(0.021880967132,0.009965148641)
//   platform yaw 90.0, bracket (0.05, -0.02, 0.5), u_T,h=(-0.009814277021, 0.022668850170), A_T=30.0
{"asin_rot90_mounting", SensorType::asin_type, {{DeviceAxis::y, true}, {DeviceAxis::x, false}},
 CalibrationModelKind::mounting, -1.4071, -0.0606, -0.1984, 90.0, true, 0.05, -0.02, 0.5, 30.0, 0.8, -1.3,
 1.3, 0.8, -0.5623256797, 1.2989407066, 1.4154735983, 293.40976983, 323.40976983, 9.817272712546e-03, -2.267576956722e-02, 1.983989234855e-02, -1.472915613930e-02},
// asin_swap_additive: asin, X=+y Y=+x, device=(-2.0, 0.7) -> X=0.7, Y=-2.0
//   u_S=(0.012217000835, -0.034899496703, 0.999316151186); additive (0.0978, -0.2199); beta_m=-0.700000000 gamma_m=-2.000149332 beta=-0.602200000 gamma=-2.220049332
//   platform yaw 180.0, bracket None, u_T,h=(-0.010510179247, 0.038735336065), A_T=250.0
{"asin_swap_additive", SensorType::asin_type, {{DeviceAxis::y, false}, {DeviceAxis::x, false}},
 CalibrationModelKind::additive, 0.0978, -0.2199, 0.0, 180.0, false, 0.0, 0.0, 0.0, 250.0, -2.0, 0.7,
 0.7, -2.0, -0.6022000000, 2.2199266501, 2.3002352867, 285.18074297, 175.18074297, 1.051865486005e-02, -3.876657299439e-02, -4.002625441881e-02, 3.374646499206e-03},
// asin_negboth_mounting: asin, X=-x Y=-y, device=(0.3, 0.9) -> X=-0.3, Y=-0.9
//   u_S=(-0.005235963831, -0.015707317312, 0.999862923038); mounting (-1.4071, -0.0606, -0.1984); u_P,h=R2(-1.4071)(u_S,h+sin k)=(-0.006762476073,-0.019009716158)
//   platform yaw 0.0, bracket (-0.1, 0.03, -0.2), u_T,h=(-0.008572281199, -0.018456307003), A_T=315.0
{"asin_negboth_mounting", SensorType::asin_type, {{DeviceAxis::x, true}, {DeviceAxis::y, true}},
 CalibrationModelKind::mounting, -1.4071, -0.0606, -0.1984, 0.0, true, -0.1, 0.03, -0.2, 315.0, 0.3, 0.9,
 -0.3, -0.9, -0.4911615490, -1.0575285411, 1.1660450602, 65.08685115, 20.08685115, 8.574056723552e-03, 1.846012974668e-02, 1.911605657696e-02, 6.990509273960e-03},
// atan_identity_mounting: atan, X=+x Y=+y, device=(1.5, -0.4) -> X=1.5, Y=-0.4
//   u_S=(0.026176310831, -0.006978868111, 0.999632980724); mounting (-1.4071, -0.0606, -0.1984); u_P,h=R2(-1.4071)(u_S,h+sin k)=(0.024854662676,-0.011055260663)
//   platform yaw 0.0, bracket None, u_T,h=(0.024854662676, -0.011055260663), A_T=10.0
{"atan_identity_mounting", SensorType::atan_type, {{DeviceAxis::x, false}, {DeviceAxis::y, false}},
 CalibrationModelKind::mounting, -1.4071, -0.0606, -0.1984, 0.0, false, 0.0, 0.0, 0.0, 10.0, 1.5, -0.4,
 1.5, -0.4, 1.4242139339, -0.6334326807, 1.5587776062, 156.02068129, 166.02068129, -2.486386367306e-02, 1.105935323162e-02, -2.640656224992e-02, 6.573772189209e-03},
// atan_rot90_additive: atan, X=+y Y=-x, device=(2.5, 1.1) -> X=1.1, Y=-2.5
//   u_S=(0.019179177413, -0.043611364131, 0.998864459310); additive (0.0978, -0.2199); beta_m=-1.098953301 gamma_m=-2.500000000 beta=-1.001153301 gamma=-2.719900000
//   platform yaw 270.0, bracket (0.02, 0.02, 0.0), u_T,h=(-0.047097072910, -0.017821598104), A_T=120.0
{"atan_rot90_additive", SensorType::atan_type, {{DeviceAxis::y, false}, {DeviceAxis::x, true}},
 CalibrationModelKind::additive, 0.0978, -0.2199, 0.0, 270.0, true, 0.02, 0.02, 0.0, 120.0, 2.5, 1.1,
 1.1, -2.5, -2.6994620946, -1.0211564152, 2.8864166338, 20.72671247, 140.72671247, 4.715689976481e-02, 1.784423666966e-02, -3.903201214947e-02, 3.191695482521e-02},
// atan_swap_mounting: atan, X=-y Y=-x, device=(-0.6, -1.7) -> X=1.7, Y=0.6
//   u_S=(0.029664618898, 0.010467175572, 0.999505101849); mounting (-1.4071, -0.0606, -0.1984); u_P,h=R2(-1.4071)(u_S,h+sin k)=(0.028770324943,0.006299863144)
//   platform yaw 45.0, bracket None, u_T,h=(0.015889015914, 0.024798367814), A_T=0.0
{"atan_swap_mounting", SensorType::atan_type, {{DeviceAxis::y, true}, {DeviceAxis::x, true}},
 CalibrationModelKind::mounting, -1.4071, -0.0606, -0.1984, 45.0, false, 0.0, 0.0, 0.0, 0.0, -0.6, -1.7,
 1.7, 0.6, 0.9104118625, 1.4209874815, 1.6877189324, 237.35116385, 237.35116385, -1.589591162500e-02, -2.480913011449e-02, -1.589591162500e-02, -2.480913011449e-02},
// atan_negboth_additive: atan, X=-x Y=-y, device=(3.0, -2.0) -> X=-3.0, Y=2.0
//   u_S=(-0.052304161838, 0.034851726290, 0.998022861376); additive (0.0978, -0.2199); beta_m=2.998175816 gamma_m=2.000000000 beta=3.095975816 gamma=1.780100000
//   platform yaw 0.0, bracket None, u_T,h=(-0.054008680374, 0.031018269662), A_T=90.0
{"atan_negboth_additive", SensorType::atan_type, {{DeviceAxis::x, true}, {DeviceAxis::y, true}},
 CalibrationModelKind::additive, 0.0978, -0.2199, 0.0, 0.0, false, 0.0, 0.0, 0.0, 90.0, 3.0, -2.0,
 -3.0, 2.0, -3.0959758163, 1.7775010493, 3.5708174757, 330.13038362, 60.13038362, 5.411373785972e-02, -3.107860628564e-02, 3.107860628564e-02, 5.411373785972e-02},
};
// clang-format on

TEST(ApplyVectors, HandComputedVectors) {
  for (const Vector& v : kVectors) {
    SCOPED_TRACE(v.name);
    SensorSetup s;
    s.type = v.type;
    s.mapping = v.mapping;
    s.calibration.model = v.model;
    if (v.model == CalibrationModelKind::additive) {
      s.calibration.pitch_correction_deg = v.c0;
      s.calibration.roll_correction_deg = v.c1;
    } else {
      s.calibration.yaw_deg = v.c0;
      s.calibration.offset_x_deg = v.c1;
      s.calibration.offset_y_deg = v.c2;
    }
    s.platform_yaw_deg = v.platform_yaw_deg;
    if (v.bracket_known) s.bracket = BracketOffset{v.bx_deg, v.by_deg, v.byaw_deg};
    s.tower_x_azimuth_deg = v.tower_az_deg;
    const auto plan = ApplyPlan::make(s);
    ASSERT_TRUE(plan.has_value()) << plan.error().message;
    const TowerTilt t = plan->apply(v.dev_x_deg, v.dev_y_deg, std::nullopt);
    ASSERT_EQ(t.status, ApplyStatus::ok);
    EXPECT_EQ(t.bracket_offset_known, v.bracket_known);
    EXPECT_DOUBLE_EQ(t.sx_deg, v.sx);
    EXPECT_DOUBLE_EQ(t.sy_deg, v.sy);
    EXPECT_NEAR(t.xt_deg, v.xt, 1e-9);
    EXPECT_NEAR(t.yt_deg, v.yt, 1e-9);
    EXPECT_NEAR(t.tilt_deg, v.tau, 1e-9);
    EXPECT_NEAR(t.lean_direction_deg, v.lean_dir, 1e-7);
    EXPECT_NEAR(t.lean_azimuth_deg, v.lean_az, 1e-7);
    EXPECT_NEAR(t.slope_xt, v.tx, 1e-13);
    EXPECT_NEAR(t.slope_yt, v.ty, 1e-13);
    EXPECT_NEAR(t.slope_n, v.tn, 1e-13);
    EXPECT_NEAR(t.slope_e, v.te, 1e-13);
  }
}

SensorSetup plain() {
  SensorSetup s;
  s.calibration.model = CalibrationModelKind::additive;
  return s;
}

// conventions.md §5: "psi = +90 deg puts x_S along y_T; a sensor so mounted reads
// X = Y_T, Y = -X_T".
TEST(ApplySigns, YawNinetyExampleOfConventions) {
  auto s = plain();
  s.platform_yaw_deg = 90.0;
  const auto plan = ApplyPlan::make(s);
  ASSERT_TRUE(plan.has_value());
  const TowerTilt t = plan->apply(0.3, -0.7, std::nullopt);  // X = 0.3, Y = -0.7
  EXPECT_NEAR(t.yt_deg, 0.3, 1e-12);                         // Y_T = X
  EXPECT_NEAR(t.xt_deg, 0.7, 1e-12);                         // X_T = -Y
}

// conventions.md §5: a tower leaning towards +x_T has t_T,x > 0 and X_T < 0; lean
// direction 0, lean azimuth A_T; 0.5 deg of lean is tan(0.5 deg) = 8.7269e-3 m/m.
TEST(ApplySigns, LeanTowardsPlusX) {
  auto s = plain();
  s.tower_x_azimuth_deg = 40.0;
  const auto plan = ApplyPlan::make(s);
  ASSERT_TRUE(plan.has_value());
  const TowerTilt t = plan->apply(-0.5, 0.0, std::nullopt);  // +x end down by 0.5 deg
  EXPECT_NEAR(t.xt_deg, -0.5, 1e-12);
  EXPECT_NEAR(t.slope_xt, 8.72686779e-3, 1e-11);
  EXPECT_NEAR(t.slope_yt, 0.0, 1e-15);
  EXPECT_NEAR(t.lean_direction_deg, 0.0, 1e-9);
  EXPECT_NEAR(t.lean_azimuth_deg, 40.0, 1e-9);
  EXPECT_NEAR(t.tilt_deg, 0.5, 1e-12);
  // north/east: 8.72686779e-3 * (cos 40, sin 40) = (6.6851686e-3, 5.6095225e-3).
  EXPECT_NEAR(t.slope_n, 6.6851686e-3, 1e-10);
  EXPECT_NEAR(t.slope_e, 5.6095225e-3, 1e-10);
  EXPECT_FALSE(t.bracket_offset_known);
}

// conventions.md §6 with Table 1: beta_true = beta_measured + 0.0978; a level sensor with
// X = 0 (beta_m = 0) gives beta = 0.0978, i.e. the +N end 0.0978 deg LOWER: X_T = -0.0978.
TEST(ApplySigns, AdditiveCorrectionIsAdded) {
  auto s = plain();
  s.calibration.pitch_correction_deg = 0.0978;
  s.calibration.roll_correction_deg = -0.2199;
  const auto plan = ApplyPlan::make(s);
  ASSERT_TRUE(plan.has_value());
  const TowerTilt t = plan->apply(0.0, 0.0, std::nullopt);
  EXPECT_NEAR(t.xt_deg, -0.0978, 1e-12);
  EXPECT_NEAR(t.yt_deg, -0.2198996796, 1e-9);  // asin(cos(0.0978) sin(-0.2199))
}

// Mounting model with psi = 0 and k equals the additive model to first order (calibration.hpp):
// at 0.6 deg of tilt the second-order difference is ~1e-5 deg.
TEST(ApplySigns, MountingWithZeroYawMatchesAdditive) {
  auto a = plain();
  a.calibration.pitch_correction_deg = 0.1;
  a.calibration.roll_correction_deg = -0.2;
  auto m = plain();
  m.calibration.model = CalibrationModelKind::mounting;
  m.calibration.offset_x_deg = -0.1;  // k_x = -k_beta
  m.calibration.offset_y_deg = -0.2;  // k_y = k_gamma
  const auto pa = ApplyPlan::make(a), pm = ApplyPlan::make(m);
  ASSERT_TRUE(pa && pm);
  const TowerTilt ta = pa->apply(0.4, -0.6, std::nullopt), tm = pm->apply(0.4, -0.6, std::nullopt);
  EXPECT_NEAR(ta.xt_deg, tm.xt_deg, 3e-5);
  EXPECT_NEAR(ta.yt_deg, tm.yt_deg, 3e-5);
}

TEST(ApplyErrors, BadSetupAndReadings) {
  auto s = plain();
  s.mapping.y = {DeviceAxis::x, true};  // X and Y both from device x
  EXPECT_FALSE(ApplyPlan::make(s).has_value());
  auto big = plain();
  big.calibration.pitch_correction_deg = 60.0;
  EXPECT_FALSE(ApplyPlan::make(big).has_value());
  const auto plan = ApplyPlan::make(plain());
  ASSERT_TRUE(plan.has_value());
  EXPECT_EQ(plan->apply(std::nan(""), 0.0, std::nullopt).status, ApplyStatus::invalid_input);
  EXPECT_EQ(plan->apply(0.0, INFINITY, std::nullopt).status, ApplyStatus::invalid_input);
  EXPECT_EQ(plan->apply(60.0, 60.0, std::nullopt).status,
            ApplyStatus::out_of_range);  // sin^2 sum > 1
  EXPECT_EQ(plan->apply(90.0, 0.0, std::nullopt).status, ApplyStatus::out_of_range);
}

TEST(ApplyErrors, PlanIsCheapAndNamesItsCalibration) {
  auto s = plain();
  s.calibration.id = "tower7-L2-2026-12-12";
  const auto plan = ApplyPlan::make(s);
  ASSERT_TRUE(plan.has_value());
  const ApplyPlan& p = *plan;
  static_assert(noexcept(p.apply(0.0, 0.0, std::nullopt)), "apply() must be noexcept (poll path)");
  EXPECT_EQ(plan->calibration_id(), "tower7-L2-2026-12-12");
  EXPECT_FALSE(plan->bracket_offset_known());
}

TEST(ApplyErrors, CalibrationFromReport) {
  CalibrationReport rep;
  rep.additive.pitch.mean_deg = 0.0978;
  rep.additive.roll.mean_deg = -0.2199;
  const auto a = calibration_from_report(rep, CalibrationModelKind::additive, "cal-1");
  ASSERT_TRUE(a.has_value());
  EXPECT_EQ(a->pitch_correction_deg, 0.0978);
  EXPECT_EQ(a->id, "cal-1");
  const auto m = calibration_from_report(rep, CalibrationModelKind::mounting, "cal-2");
  ASSERT_FALSE(m.has_value());
  EXPECT_EQ(m.error().code, Errc::not_estimable);
  rep.mounting.yaw_estimable = true;
  rep.mounting.yaw_deg = -1.4;
  rep.mounting.offset_x_deg = -0.06;
  rep.mounting.offset_y_deg = -0.2;
  const auto m2 = calibration_from_report(rep, CalibrationModelKind::mounting, "cal-2");
  ASSERT_TRUE(m2.has_value());
  EXPECT_EQ(m2->yaw_deg, -1.4);
  EXPECT_EQ(m2->offset_x_deg, -0.06);
}

}  // namespace
}  // namespace plumb::model
