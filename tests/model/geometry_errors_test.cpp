// SPDX-License-Identifier: Apache-2.0
// Every degenerate input of the geometry part gives its own GeometryErrc, never a NaN.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "geometry_test_util.hpp"
#include "plumb/model/attitude.hpp"
#include "plumb/model/geometry.hpp"
#include "plumb/model/precision.hpp"
#include "plumb/model/rigid_fit.hpp"

namespace plumb::model {
namespace {

using testing::reduced;
using testing::tv1_observations;
constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

const std::vector<LayoutPoint> kLayout = {
    {"P1", {0.0, 0.0, 0.0}}, {"P2", {0.2, 0.0, 0.0}}, {"P3", {0.0, 0.2, 0.0}}};

GeometryErrc reduce_code(std::vector<Observation> obs) {
  auto r = reduce_observations(obs);
  EXPECT_FALSE(r);
  return r ? GeometryErrc::invalid_argument : r.error().code;
}

GeometryErrc solve_code(const std::vector<Observation>& obs) {
  auto red = reduce_observations(obs);
  if (!red) return red.error().code;
  auto r = solve_attitude(*red, 0.0);
  EXPECT_FALSE(r);
  return r ? GeometryErrc::invalid_argument : r.error().code;
}

TEST(GeometryErrors, NonFiniteValues) {
  for (double bad : {kNan, kInf, -kInf}) {
    auto o = tv1_observations();
    o[1].hz_deg = bad;
    EXPECT_EQ(reduce_code(o), GeometryErrc::non_finite_value);
    o = tv1_observations();
    o[2].s_m = bad;
    EXPECT_EQ(reduce_code(o), GeometryErrc::non_finite_value);
  }
  EXPECT_EQ(solve_three_prisms({kNan, 0, 0}, {1, 0, 0}, {0, 1, 0}).error().code,
            GeometryErrc::non_finite_value);
  EXPECT_EQ(solve_attitude(reduced(tv1_observations()), kNan).error().code,
            GeometryErrc::non_finite_value);
  auto layout = kLayout;
  layout[1].p_m[2] = kInf;
  EXPECT_EQ(validate_layout(layout).error().code, GeometryErrc::non_finite_value);
}

TEST(GeometryErrors, ZeroOrNegativeDistance) {
  for (double bad : {0.0, -9.9}) {
    auto o = tv1_observations();
    o[0].s_m = bad;
    EXPECT_EQ(reduce_code(o), GeometryErrc::non_positive_distance);
  }
  auto red = reduced(tv1_observations());
  red[0].s_m = 0.0;  // bypassing the reduction
  EXPECT_EQ(solve_attitude(red, 0.0).error().code, GeometryErrc::non_positive_distance);
  EXPECT_EQ(fit_rigid(red, kLayout, 0.0).error().code, GeometryErrc::non_positive_distance);
}

TEST(GeometryErrors, AnglesOutOfRange) {
  auto o = tv1_observations();
  o[0].v_deg = 360.0;
  EXPECT_EQ(reduce_code(o), GeometryErrc::angle_out_of_range);
  o = tv1_observations();
  o[0].hz_deg = -0.5;
  EXPECT_EQ(reduce_code(o), GeometryErrc::angle_out_of_range);
}

TEST(GeometryErrors, EmptyPrismId) {
  auto o = tv1_observations();
  o[0].prism.clear();
  EXPECT_EQ(reduce_code(o), GeometryErrc::invalid_argument);
}

TEST(GeometryErrors, InconsistentRepeats) {
  auto o = tv1_observations();
  auto again = o[1];
  again.hz_deg += 0.5;  // another target, not a repeat
  o.push_back(again);
  EXPECT_EQ(reduce_code(o), GeometryErrc::inconsistent_repeats);
  o = tv1_observations();
  again = o[2];
  again.s_m += 0.05;
  o.push_back(again);
  EXPECT_EQ(reduce_code(o), GeometryErrc::inconsistent_repeats);
}

TEST(GeometryErrors, FewerThanThreePrisms) {
  auto o = tv1_observations();
  o.pop_back();
  EXPECT_EQ(solve_code(o), GeometryErrc::too_few_prisms);
  auto red = reduced(o);
  EXPECT_EQ(fit_rigid(red, kLayout, 0.0).error().code, GeometryErrc::too_few_prisms);
  EXPECT_EQ(
      validate_layout(std::vector<LayoutPoint>(kLayout.begin(), kLayout.begin() + 2)).error().code,
      GeometryErrc::too_few_prisms);
}

TEST(GeometryErrors, MissingAndUnknownPrisms) {
  auto o = tv1_observations();
  o[2].prism = "P4";
  EXPECT_EQ(solve_code(o), GeometryErrc::missing_prism);
  EXPECT_EQ(fit_rigid(reduced(o), kLayout, 0.0).error().code, GeometryErrc::unknown_prism);
  o = tv1_observations();
  auto extra = o[2];
  extra.prism = "P9";
  extra.hz_deg += 1.0;
  o.push_back(extra);
  EXPECT_EQ(solve_code(o), GeometryErrc::unknown_prism);
}

TEST(GeometryErrors, DuplicatePrismIds) {
  auto red = reduced(tv1_observations());
  red[2].prism = "P2";  // two different points both called P2
  EXPECT_EQ(solve_attitude(red, 0.0).error().code, GeometryErrc::duplicate_prism);
  EXPECT_EQ(fit_rigid(red, kLayout, 0.0).error().code, GeometryErrc::duplicate_prism);
  auto layout = kLayout;
  layout.push_back({"P2", {0.3, 0.3, 0.0}});
  EXPECT_EQ(validate_layout(layout).error().code, GeometryErrc::duplicate_prism);
}

TEST(GeometryErrors, CoincidentPrisms) {
  const Vec3 x1{10, 0, 0};
  EXPECT_EQ(solve_three_prisms(x1, x1, {10, 1, 0}).error().code, GeometryErrc::coincident_prisms);
  EXPECT_EQ(solve_three_prisms(x1, {10, 1, 0}, {10, 1, 0}).error().code,
            GeometryErrc::coincident_prisms);
  auto o = tv1_observations();
  o[2].prism = "P3";
  o[2].hz_deg = o[0].hz_deg;  // P3 observed where P1 is
  o[2].v_deg = o[0].v_deg;
  o[2].s_m = o[0].s_m;
  EXPECT_EQ(solve_code(o), GeometryErrc::coincident_prisms);
  auto layout = kLayout;
  layout[2].p_m = layout[1].p_m;
  EXPECT_EQ(validate_layout(layout).error().code, GeometryErrc::coincident_prisms);
}

TEST(GeometryErrors, CollinearPrisms) {
  EXPECT_EQ(solve_three_prisms({10, 0, 0}, {10, 0.2, 0}, {10, 0.4, 0}).error().code,
            GeometryErrc::collinear_prisms);
  EXPECT_EQ(solve_three_prisms({10, 0, 0}, {10, 0.2, 0}, {10, -0.3, 0}).error().code,
            GeometryErrc::collinear_prisms);
  auto layout = kLayout;
  layout[2].p_m = {0.4, 0.0, 0.0};
  EXPECT_EQ(validate_layout(layout).error().code, GeometryErrc::collinear_prisms);
  // Measured prisms collinear although the layout is not.
  const Attitude level{0, 0, 0, true};
  const std::vector<LayoutPoint> line = {
      {"P1", {0, 0, 0}}, {"P2", {0.2, 0, 0}}, {"P3", {0.4, 0, 0}}};
  auto red = reduced(simulate_observations(level, {10, 0, 0}, line, 0.0, Face::one));
  EXPECT_EQ(fit_rigid(red, kLayout, 0.0).error().code, GeometryErrc::collinear_prisms);
}

TEST(GeometryErrors, SpacingTooSmall) {
  // Absolute limit (5 mm spacing).
  EXPECT_EQ(solve_three_prisms({10, 0, 0}, {10, 0.005, 0}, {9.995, 0, 0}).error().code,
            GeometryErrc::spacing_too_small);
  // Precision limit: 5 cm at 150 m predicts ~2.4 deg of noise.
  const Attitude level{90, 0, 0, true};
  const std::vector<LayoutPoint> small = {
      {"P1", {0, 0, 0}}, {"P2", {0.05, 0, 0}}, {"P3", {0, 0.05, 0}}};
  auto red = reduced(simulate_observations(level, {150, 0, 0}, small, 0.0, Face::one));
  auto r = solve_attitude(red, 0.0);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, GeometryErrc::spacing_too_small);
  // ... and the same bracket at 2 m is fine.
  red = reduced(simulate_observations(level, {2, 0, 0}, small, 0.0, Face::one));
  EXPECT_TRUE(solve_attitude(red, 0.0));
  red = reduced(simulate_observations(level, {150, 0, 0}, small, 0.0, Face::one));
  EXPECT_EQ(fit_rigid(red, small, 0.0).error().code, GeometryErrc::spacing_too_small);
  auto layout = kLayout;
  for (auto& p : layout) p.p_m = {p.p_m[0] / 100, p.p_m[1] / 100, 0};
  EXPECT_EQ(validate_layout(layout).error().code, GeometryErrc::spacing_too_small);
}

TEST(GeometryErrors, P3OnTheWrongSide) {
  auto o = tv1_observations();
  std::swap(o[1].prism, o[2].prism);  // P2 and P3 labels swapped
  EXPECT_EQ(solve_code(o), GeometryErrc::wrong_side);
  // Measured mirror image of the layout: the fit would turn the platform upside down.
  EXPECT_EQ(fit_rigid(reduced(o), kLayout, 0.0).error().code, GeometryErrc::wrong_side);
  auto layout = kLayout;
  layout[2].p_m = {0.0, -0.2, 0.0};
  EXPECT_EQ(validate_layout(layout).error().code, GeometryErrc::wrong_side);
}

TEST(GeometryErrors, InvalidPrecision) {
  const auto red = reduced(tv1_observations());
  EXPECT_EQ(fit_rigid(red, kLayout, 0.0, {kNan, 2, 2}).error().code,
            GeometryErrc::invalid_precision);
  EXPECT_EQ(fit_rigid(red, kLayout, 0.0, {0, 0, 0}).error().code, GeometryErrc::invalid_precision);
  // Distance-only precision leaves the point covariance singular: the fit cannot weight.
  EXPECT_EQ(fit_rigid(red, kLayout, 0.0, {0, 2, 2}).error().code, GeometryErrc::invalid_precision);
}

TEST(GeometryErrors, EveryErrcHasAName) {
  for (int c = 1; c <= static_cast<int>(GeometryErrc::no_convergence); ++c) {
    EXPECT_STRNE(to_string(static_cast<GeometryErrc>(c)), "unknown") << c;
  }
}

}  // namespace
}  // namespace plumb::model
