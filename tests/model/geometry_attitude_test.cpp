// SPDX-License-Identifier: Apache-2.0
// Tests of the corrected three-prism attitude (docs/geodesy.md eqs. 3-9): TV1, signs, omega, round
// trips.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <sstream>

#include "geometry_test_util.hpp"
#include "plumb/model/attitude.hpp"
#include "plumb/units.hpp"

namespace plumb::model {
namespace {

using testing::kTv1AlphaDeg;
using testing::kTv1BetaDeg;
using testing::kTv1GammaDeg;
using testing::reduced;
using testing::tv1_observations;

TEST(GeometryAttitude, Tv1FromRoundedInputs) {
  const auto obs = reduced(tv1_observations());
  auto sol = solve_attitude(obs, 0.0);
  ASSERT_TRUE(sol) << sol.error().message;
  EXPECT_NEAR(sol->attitude.alpha_deg, kTv1AlphaDeg, 1e-6);
  EXPECT_NEAR(sol->attitude.beta_deg, kTv1BetaDeg, 1e-6);
  EXPECT_NEAR(sol->attitude.gamma_deg, kTv1GammaDeg, 1e-6);
  EXPECT_TRUE(sol->attitude.oriented);
  EXPECT_NEAR(sol->s12_m, 0.2, 1e-8);
  EXPECT_NEAR(sol->s13_m, 0.2, 1e-8);
  EXPECT_NEAR(sol->theta_deg, 90.0, 1e-5);
  EXPECT_NEAR(sol->x_p1_m[0], 9.8, 1e-8);
  EXPECT_NEAR(sol->x_p1_m[1], 1.7, 1e-8);
  EXPECT_NEAR(sol->x_p1_m[2], -0.35, 1e-8);
}

TEST(GeometryAttitude, Tv1Intermediates) {
  // docs/geodesy.md TV1: d2 and d3 (eq. 4 differences) to the published digits (rounded inputs).
  const auto o = tv1_observations();
  const Vec3 x1 = polar_to_neu(o[0].hz_deg, o[0].v_deg, o[0].s_m, 0.0);
  const Vec3 x2 = polar_to_neu(o[1].hz_deg, o[1].v_deg, o[1].s_m, 0.0);
  const Vec3 x3 = polar_to_neu(o[2].hz_deg, o[2].v_deg, o[2].s_m, 0.0);
  const Vec3 d2_ref{0.173167094, 0.09997806835, 0.004188483977};
  const Vec3 d3_ref{-0.1000278464, 0.1731802102, 0.001744924325};
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(x2[i] - x1[i], d2_ref[i], 1e-8) << i;  // inputs rounded to 1e-8 deg, 1e-9 m
    EXPECT_NEAR(x3[i] - x1[i], d3_ref[i], 1e-8) << i;
  }
}

TEST(GeometryAttitude, PitchAndRollIndependentOfOmega) {
  // An instrument whose circle zero points at azimuth omega reads Hz = A - omega.
  for (double omega : {0.0, 37.5, 181.0, 359.0}) {
    auto obs = tv1_observations();
    for (auto& o : obs) o.hz_deg = units::wrap_360_deg(o.hz_deg - omega);
    const auto red = reduced(obs);
    auto oriented = solve_attitude(red, omega);
    auto unoriented = solve_attitude(red, std::nullopt);
    ASSERT_TRUE(oriented);
    ASSERT_TRUE(unoriented);
    EXPECT_TRUE(oriented->attitude.oriented);
    EXPECT_FALSE(unoriented->attitude.oriented);
    EXPECT_NEAR(oriented->attitude.alpha_deg, kTv1AlphaDeg, 1e-6);
    EXPECT_NEAR(units::wrap_180_deg(unoriented->attitude.alpha_deg - (kTv1AlphaDeg - omega)), 0.0,
                1e-6);
    EXPECT_NEAR(unoriented->attitude.beta_deg, oriented->attitude.beta_deg, 1e-9);
    EXPECT_NEAR(unoriented->attitude.gamma_deg, oriented->attitude.gamma_deg, 1e-9);
  }
}

TEST(GeometryAttitude, SignConventions) {
  // conventions §3: beta > 0 when P2 is lower; gamma > 0 when the +E_PT end is higher.
  const Vec3 x1{10.0, 0.0, 0.0};
  auto lower_p2 = solve_three_prisms(x1, {10.0, 0.5, -0.01}, {9.5, 0.0, 0.0});
  ASSERT_TRUE(lower_p2);
  EXPECT_NEAR(lower_p2->attitude.alpha_deg, 90.0, 1e-9);  // P1->P2 due east
  EXPECT_GT(lower_p2->attitude.beta_deg, 0.0);
  EXPECT_NEAR(lower_p2->attitude.gamma_deg, 0.0, 1e-9);
  // E_PT is 90 deg clockwise from N_PT = east, i.e. south: P3 south of P1 and higher.
  auto higher_e = solve_three_prisms(x1, {10.0, 0.5, 0.0}, {9.5, 0.0, 0.01});
  ASSERT_TRUE(higher_e);
  EXPECT_NEAR(higher_e->attitude.beta_deg, 0.0, 1e-9);
  EXPECT_GT(higher_e->attitude.gamma_deg, 0.0);
  EXPECT_NEAR(higher_e->attitude.gamma_deg, units::rad_to_deg(std::atan(0.01 / 0.5)), 1e-9);
}

TEST(GeometryAttitude, RotationMatrixRoundTrip) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-80.0, 80.0);
  for (int i = 0; i < 100; ++i) {
    const double a = 2.0 * u(rng), b = u(rng), g = 2.0 * u(rng);
    const Attitude back = attitude_from_matrix(rotation_matrix(a, b, g));
    EXPECT_NEAR(back.alpha_deg, a, 1e-9);
    EXPECT_NEAR(back.beta_deg, b, 1e-9);
    EXPECT_NEAR(back.gamma_deg, g, 1e-9);
  }
  // Eq. 1 element check: R = Rz Ry Rx, R20 = -sin(beta).
  const Mat3 r = rotation_matrix(0.0, 30.0, 0.0);
  EXPECT_NEAR(r[2][0], -0.5, 1e-15);
  EXPECT_NEAR(r[0][2], 0.5, 1e-15);
}

TEST(GeometryAttitude, RandomRoundTripPaperMethod) {
  std::mt19937_64 rng(20261212);
  double worst_deg = 0.0;
  for (int trial = 0; trial < 600; ++trial) {
    const auto s = testing::random_scenario(rng);
    auto obs = testing::observe(s, trial % 3);
    std::shuffle(obs.begin(), obs.end(), rng);  // rows in any order
    const auto red = reduced(obs);
    ASSERT_EQ(red.size(), 3u);
    auto sol = solve_attitude(red, s.omega_deg);
    ASSERT_TRUE(sol) << trial << ": " << sol.error().message;
    const double e =
        std::max({std::fabs(units::wrap_180_deg(sol->attitude.alpha_deg - s.truth.alpha_deg)),
                  std::fabs(sol->attitude.beta_deg - s.truth.beta_deg),
                  std::fabs(sol->attitude.gamma_deg - s.truth.gamma_deg)});
    worst_deg = std::max(worst_deg, e);
    ASSERT_LT(e, 1e-9) << "trial " << trial;
    // Unoriented: beta and gamma unchanged.
    auto un = solve_attitude(red, std::nullopt);
    ASSERT_TRUE(un);
    EXPECT_NEAR(un->attitude.beta_deg, s.truth.beta_deg, 1e-9);
    EXPECT_NEAR(un->attitude.gamma_deg, s.truth.gamma_deg, 1e-9);
  }
  std::ostringstream os;
  os << std::scientific << worst_deg;
  RecordProperty("worst_error_deg", os.str());
}

}  // namespace
}  // namespace plumb::model
