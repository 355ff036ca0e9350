// SPDX-License-Identifier: Apache-2.0
// Tower top displacement: trapezoid against hand-computed cases (tower.hpp, docs/geodesy.md).
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <numbers>
#include <vector>

#include "plumb/model/apply.hpp"
#include "plumb/model/tower.hpp"

namespace plumb::model {
namespace {

// The hand-computed displacements (m) of a profile, each to 1e-15 m: (dx_t, dy_t) at each
// level, and (dx_t, dy_t, dn, de) at the top.
void expect_displacements(const TowerProfile& p,
                          const std::vector<std::array<double, 2>>& at_levels_dx_dy_m,
                          const std::array<double, 4>& top_dx_dy_dn_de_m) {
  ASSERT_EQ(p.at_levels.size(), at_levels_dx_dy_m.size());
  for (std::size_t k = 0; k < at_levels_dx_dy_m.size(); ++k) {
    EXPECT_NEAR(p.at_levels[k].dx_t_m, at_levels_dx_dy_m[k][0], 1e-15) << "level " << k;
    EXPECT_NEAR(p.at_levels[k].dy_t_m, at_levels_dx_dy_m[k][1], 1e-15) << "level " << k;
  }
  EXPECT_NEAR(p.top.dx_t_m, top_dx_dy_dn_de_m[0], 1e-15);
  EXPECT_NEAR(p.top.dy_t_m, top_dx_dy_dn_de_m[1], 1e-15);
  EXPECT_NEAR(p.top.dn_m, top_dx_dy_dn_de_m[2], 1e-15);
  EXPECT_NEAR(p.top.de_m, top_dx_dy_dn_de_m[3], 1e-15);
}

// docs/geodesy.md / conventions.md §5: "0.01 deg of tilt over 50 m is 8.7 mm":
// 50 m * tan(0.01 deg) = 50 * 1.745329e-4 = 8.7266e-3 m. Here through the whole chain: a
// sensor at 20 m reading X = -0.01 deg (+x end down: the tower leans to +x_T), the whole tower
// leaning rigidly, i.e. on a rotating foundation (L1's slope held down to the base).
TEST(TowerDisplacement, HundredthOfADegreeOverFiftyMetres) {
  SensorSetup s;
  const auto plan = ApplyPlan::make(s);
  ASSERT_TRUE(plan.has_value());
  const TowerTilt t = plan->apply(-0.01, 0.0, std::nullopt);
  const std::vector<LevelSlope> levels{{20.0, t.slope_xt, t.slope_yt}};
  const auto p = tower_profile(levels, 50.0, 0.0, BaseSegment::rotating);
  ASSERT_TRUE(p.has_value());
  EXPECT_NEAR(p->top.dx_t_m * 1000.0, 8.7266, 1e-4);
  EXPECT_NEAR(std::round(p->top.dx_t_m * 10000.0) / 10.0, 8.7, 1e-12);  // "8.7 mm"
  EXPECT_NEAR(p->top.dy_t_m, 0.0, 1e-15);
}

// Hand computation, three levels, H = 60 m, A_T = 90 deg (x_T points east), rotating
// foundation (L1's slope held from L1 down to the base):
//   h = 10, 30, 45 m; t_x = 1e-4, 3e-4, 2e-4; t_y = -2e-4, 0, 1e-4
//   d_1 = 10 * (1e-4, -2e-4)                     = (1.0e-3, -2.0e-3)
//   d_2 = d_1 + 20 * ((1e-4+3e-4)/2, (-2e-4+0)/2) = (1.0e-3 + 4.0e-3, -2.0e-3 - 2.0e-3)
//                                                 = (5.0e-3, -4.0e-3)
//   d_3 = d_2 + 15 * ((3e-4+2e-4)/2, (0+1e-4)/2)  = (5.0e-3 + 3.75e-3, -4.0e-3 + 0.75e-3)
//                                                 = (8.75e-3, -3.25e-3)
//   top = d_3 + 15 * (2e-4, 1e-4)                 = (11.75e-3, -1.75e-3)
//   N/E with A_T = 90: n = cos90 dx - sin90 dy = +1.75e-3, e = sin90 dx + cos90 dy = 11.75e-3.
TEST(TowerDisplacement, TrapezoidHandComputedRotatingFoundation) {
  const std::vector<LevelSlope> levels{{10, 1e-4, -2e-4}, {30, 3e-4, 0}, {45, 2e-4, 1e-4}};
  const auto p = tower_profile(levels, 60.0, 90.0, BaseSegment::rotating);
  ASSERT_TRUE(p.has_value()) << p.error().message;
  ASSERT_EQ(p->at_levels.size(), 3u);
  expect_displacements(*p, {{1.0e-3, -2.0e-3}, {5.0e-3, -4.0e-3}, {8.75e-3, -3.25e-3}},
                       {11.75e-3, -1.75e-3, 1.75e-3, 11.75e-3});
}

// The same levels over a fixed base (the default): zero slope at height 0, so the base
// segment is a trapezoid from 0 to t_1:
//   d_1 = 10 * (0 + (1e-4, -2e-4)) / 2           = (0.5e-3, -1.0e-3)
//   d_2 = d_1 + 20 * ((1e-4+3e-4)/2, (-2e-4+0)/2) = (4.5e-3, -3.0e-3)
//   d_3 = d_2 + 15 * ((3e-4+2e-4)/2, (0+1e-4)/2)  = (8.25e-3, -2.25e-3)
//   top = d_3 + 15 * (2e-4, 1e-4)                 = (11.25e-3, -0.75e-3)
//   N/E with A_T = 90: n = -dy = 0.75e-3, e = dx = 11.25e-3.
TEST(TowerDisplacement, TrapezoidHandComputedFixedBase) {
  const std::vector<LevelSlope> levels{{10, 1e-4, -2e-4}, {30, 3e-4, 0}, {45, 2e-4, 1e-4}};
  const auto p = tower_profile(levels, 60.0, 90.0, BaseSegment::fixed);
  ASSERT_TRUE(p.has_value()) << p.error().message;
  ASSERT_EQ(p->at_levels.size(), 3u);
  expect_displacements(*p, {{0.5e-3, -1.0e-3}, {4.5e-3, -3.0e-3}, {8.25e-3, -2.25e-3}},
                       {11.25e-3, -0.75e-3, 0.75e-3, 11.25e-3});
  EXPECT_STREQ(to_string(BaseSegment::fixed), "fixed");
  EXPECT_STREQ(to_string(BaseSegment::rotating), "rotating");
}

// Change since a reference epoch: constant slopes (built-in lean) cancel; only the change
// integrates. Reference as above; now every t_x larger by 1e-4: on a rotating foundation the
// change is 60 m * 1e-4 = 6 mm along x_T (north with A_T = 0); over a fixed base the base
// segment counts half: 1e-4 * (10/2 + 50) = 5.5 mm.
TEST(TowerDisplacement, ChangeSinceReference) {
  const std::vector<LevelSlope> ref{{10, 1e-4, -2e-4}, {30, 3e-4, 0}, {45, 2e-4, 1e-4}};
  const std::vector<LevelSlope> now{{10, 2e-4, -2e-4}, {30, 4e-4, 0}, {45, 3e-4, 1e-4}};
  const auto d = displacement_change(now, ref, 60.0, 0.0, BaseSegment::rotating);
  ASSERT_TRUE(d.has_value());
  EXPECT_NEAR(d->dx_t_m, 6.0e-3, 1e-15);
  EXPECT_NEAR(d->dy_t_m, 0.0, 1e-15);
  EXPECT_NEAR(d->dn_m, 6.0e-3, 1e-15);
  EXPECT_NEAR(d->de_m, 0.0, 1e-15);
  const auto f = displacement_change(now, ref, 60.0, 0.0, BaseSegment::fixed);
  ASSERT_TRUE(f.has_value());
  EXPECT_NEAR(f->dx_t_m, 5.5e-3, 1e-15);
  EXPECT_NEAR(f->dy_t_m, 0.0, 1e-15);
  const std::vector<LevelSlope> fewer{{10, 2e-4, -2e-4}, {30, 4e-4, 0}};
  EXPECT_FALSE(displacement_change(fewer, ref, 60.0, 0.0, BaseSegment::fixed).has_value());
  const std::vector<LevelSlope> moved{{10, 2e-4, -2e-4}, {31, 4e-4, 0}, {45, 3e-4, 1e-4}};
  EXPECT_FALSE(displacement_change(moved, ref, 60.0, 0.0, BaseSegment::fixed).has_value());
}

TEST(TowerDisplacement, InvalidInput) {
  constexpr auto kFixed = BaseSegment::fixed;
  EXPECT_FALSE(tower_profile({}, 50.0, 0.0, kFixed).has_value());
  const std::vector<LevelSlope> unordered{{30, 0, 0}, {10, 0, 0}};
  EXPECT_FALSE(tower_profile(unordered, 50.0, 0.0, kFixed).has_value());
  const std::vector<LevelSlope> same{{10, 0, 0}, {10, 0, 0}};
  EXPECT_FALSE(tower_profile(same, 50.0, 0.0, kFixed).has_value());
  const std::vector<LevelSlope> one{{40, 0, 0}};
  EXPECT_FALSE(tower_profile(one, 30.0, 0.0, kFixed).has_value());  // top below the level
  const std::vector<LevelSlope> below{{-1, 0, 0}};
  EXPECT_FALSE(tower_profile(below, 30.0, 0.0, kFixed).has_value());
  const std::vector<LevelSlope> nan{{10, std::nan(""), 0}};
  EXPECT_FALSE(tower_profile(nan, 30.0, 0.0, kFixed).has_value());
}

// Change since a reference epoch from the levels' axis tilts (what the tower values store).
// Two levels at 10 and 30 m, H = 40 m, A_T = 0. Reference X_T = -0.01, -0.02 deg, Y_T = 0.02,
// 0; now X_T = -0.03, -0.05, Y_T = 0.02, 0.01. Tilt changes: L1 (-0.02, 0), L2 (-0.03, +0.01).
// Slope changes (tan of the tilt change to 1e-10 at these angles, sign of §5: t_x = -u_x/u_z):
// L1 dt = (tan 0.02 deg, 0) = (3.49066e-4, 0), L2 dt = (tan 0.03 deg, -tan 0.01 deg)
// = (5.23599e-4, -1.74533e-4). Fixed base:
//   dx = 10 (0 + 3.49066e-4)/2 + 20 (3.49066e-4 + 5.23599e-4)/2 + 10 * 5.23599e-4 = 1.570797e-2
//   dy = 20 (0 - 1.74533e-4)/2 + 10 * (-1.74533e-4)                            = -3.49066e-3
// Rotating foundation: dx + 10 * 3.49066e-4 / 2 = 1.745330e-2, dy unchanged.
TEST(TowerDisplacement, TowerChangeFromStoredTilts) {
  const std::vector<LevelAxisTilt> ref{{10, -0.01, 0.02}, {30, -0.02, 0.0}};
  const std::vector<LevelAxisTilt> now{{10, -0.03, 0.02}, {30, -0.05, 0.01}};
  const auto c = tower_change(now, ref, 40.0, 0.0, BaseSegment::fixed);
  ASSERT_TRUE(c.has_value()) << c.error().message;
  ASSERT_EQ(c->levels.size(), 2u);
  EXPECT_NEAR(c->levels[0].dxt_deg, -0.02, 1e-15);
  EXPECT_NEAR(c->levels[0].dyt_deg, 0.0, 1e-15);
  EXPECT_NEAR(c->levels[1].dxt_deg, -0.03, 1e-15);
  EXPECT_NEAR(c->levels[1].dyt_deg, 0.01, 1e-15);
  EXPECT_DOUBLE_EQ(c->levels[1].height_m, 30.0);
  EXPECT_NEAR(c->top.dx_t_m, 1.570797e-2, 1e-8);
  EXPECT_NEAR(c->top.dy_t_m, -3.49066e-3, 1e-8);
  EXPECT_NEAR(c->top.dn_m, c->top.dx_t_m, 1e-15);  // A_T = 0: x_T is north
  // Per level (the plot's profile of the change): d_1 = 10 (0 + 3.49066e-4)/2 = 1.74533e-3,
  // d_2 = d_1 + 20 (3.49066e-4 + 5.23599e-4)/2 = 1.047198e-2, dy_2 = 20 (0 - 1.74533e-4)/2.
  ASSERT_EQ(c->at_levels.size(), 2u);
  EXPECT_NEAR(c->at_levels[0].dx_t_m, 1.74533e-3, 1e-8);
  EXPECT_NEAR(c->at_levels[0].dy_t_m, 0.0, 1e-9);  // u_z couples the axes: 2e-10
  EXPECT_NEAR(c->at_levels[1].dx_t_m, 1.047198e-2, 1e-8);
  EXPECT_NEAR(c->at_levels[1].dy_t_m, -1.74533e-3, 1e-8);
  EXPECT_NEAR(c->at_levels[1].de_m, c->at_levels[1].dy_t_m, 1e-15);
  const auto r = tower_change(now, ref, 40.0, 0.0, BaseSegment::rotating);
  ASSERT_TRUE(r.has_value());
  EXPECT_NEAR(r->top.dx_t_m, 1.745330e-2, 1e-8);
  EXPECT_NEAR(r->top.dy_t_m, -3.49066e-3, 1e-8);
  // The reference against itself: no change at all.
  const auto zero = tower_change(ref, ref, 40.0, 0.0, BaseSegment::fixed);
  ASSERT_TRUE(zero.has_value());
  EXPECT_EQ(zero->top.dx_t_m, 0.0);
  EXPECT_EQ(zero->levels[0].dxt_deg, 0.0);
  // Levels that differ between the epochs are refused, not compared.
  const std::vector<LevelAxisTilt> fewer{{10, -0.03, 0.02}};
  EXPECT_FALSE(tower_change(fewer, ref, 40.0, 0.0, BaseSegment::fixed).has_value());
  const std::vector<LevelAxisTilt> moved{{10, -0.03, 0.02}, {31, -0.05, 0.01}};
  EXPECT_FALSE(tower_change(moved, ref, 40.0, 0.0, BaseSegment::fixed).has_value());
  const std::vector<LevelAxisTilt> bad{{10, NAN, 0.0}, {30, 0.0, 0.0}};
  EXPECT_FALSE(tower_change(bad, ref, 40.0, 0.0, BaseSegment::fixed).has_value());
  // slope_from_tilt follows §5: X_T < 0 (leaning to +x_T) gives t_x > 0.
  const auto sl = slope_from_tilt({20, -0.5, 0.0});
  ASSERT_TRUE(sl.has_value());
  EXPECT_NEAR(sl->slope_xt, 8.72686779e-3, 1e-11);
  EXPECT_NEAR(sl->slope_yt, 0.0, 1e-15);
}

}  // namespace
}  // namespace plumb::model
