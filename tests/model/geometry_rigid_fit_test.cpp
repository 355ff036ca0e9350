// SPDX-License-Identifier: Apache-2.0
// Tests of the weighted least-squares rigid-body fit: round trips, TV1, statistics, layout check.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "geometry_test_util.hpp"
#include "plumb/model/rigid_fit.hpp"
#include "plumb/units.hpp"

namespace plumb::model {
namespace {

using testing::reduced;

const std::vector<LayoutPoint> kTv1Layout = {
    {"P1", {0.0, 0.0, 0.0}}, {"P2", {0.2, 0.0, 0.0}}, {"P3", {0.0, 0.2, 0.0}}};

TEST(GeometryRigidFit, Tv1WithItsLayout) {
  auto fit = fit_rigid(reduced(testing::tv1_observations()), kTv1Layout, 0.0);
  ASSERT_TRUE(fit) << fit.error().message;
  EXPECT_NEAR(fit->attitude.alpha_deg, testing::kTv1AlphaDeg, 1e-6);
  EXPECT_NEAR(fit->attitude.beta_deg, testing::kTv1BetaDeg, 1e-6);
  EXPECT_NEAR(fit->attitude.gamma_deg, testing::kTv1GammaDeg, 1e-6);
  EXPECT_TRUE(fit->attitude.oriented);
  EXPECT_EQ(fit->redundancy, 3);
  EXPECT_EQ(fit->residuals.size(), 3u);
  EXPECT_LT(fit->sigma0, 0.01);  // rounded inputs: residuals far below the instrument noise
  EXPECT_NEAR(fit->translation_m[0], 9.8, 1e-8);
  ASSERT_EQ(fit->layout_check.size(), 3u);
  EXPECT_TRUE(fit->layout_ok);
  EXPECT_GT(fit->sigma.beta_deg, 0.0);
}

TEST(GeometryRigidFit, RandomRoundTrip) {
  std::mt19937_64 rng(99);
  for (int trial = 0; trial < 400; ++trial) {
    const auto s = testing::random_scenario(rng, trial % 3);  // 3, 4 or 5 prisms
    auto obs = testing::observe(s, trial % 3);
    std::shuffle(obs.begin(), obs.end(), rng);
    const auto red = reduced(obs);
    auto fit = fit_rigid(red, s.layout, s.omega_deg);
    ASSERT_TRUE(fit) << trial << ": " << fit.error().message;
    EXPECT_NEAR(units::wrap_180_deg(fit->attitude.alpha_deg - s.truth.alpha_deg), 0.0, 1e-9)
        << trial;
    EXPECT_NEAR(fit->attitude.beta_deg, s.truth.beta_deg, 1e-9) << trial;
    EXPECT_NEAR(fit->attitude.gamma_deg, s.truth.gamma_deg, 1e-9) << trial;
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(fit->translation_m[i], s.x_origin_m[i], 1e-9);
    for (const auto& r : fit->residuals) EXPECT_LT(r.norm_m, 1e-9);
    EXPECT_TRUE(fit->layout_ok);
    // Unoriented: pitch and roll unchanged.
    auto un = fit_rigid(red, s.layout, std::nullopt);
    ASSERT_TRUE(un);
    EXPECT_FALSE(un->attitude.oriented);
    EXPECT_NEAR(un->attitude.beta_deg, s.truth.beta_deg, 1e-9);
    EXPECT_NEAR(un->attitude.gamma_deg, s.truth.gamma_deg, 1e-9);
  }
}

// Adds Gaussian instrument noise to observations (per reading: 2", 2 mm + 2 ppm).
std::vector<ReducedObservation> noisy(std::vector<ReducedObservation> obs, std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  for (auto& o : obs) {
    const ObservationSigma s = observation_sigma(o, {});
    o.hz_deg += units::rad_to_deg(s.hz_rad) * n(rng);
    o.v_deg += units::rad_to_deg(s.v_rad) * n(rng);
    o.s_m += s.s_m * n(rng);
  }
  return obs;
}

TEST(GeometryRigidFit, CovarianceAndSigma0MatchSimulation) {
  // Five prisms at 20 m: the a-priori covariance must match the scatter of the estimates and
  // E[sigma0^2] = 1 when the weights are right.
  std::mt19937_64 rng(5);
  testing::Scenario s = testing::random_scenario(rng, 2);
  s.x_origin_m = {20.0, 3.0, 1.0};
  const auto clean = reduced(testing::observe(s, 0));
  auto nominal = fit_rigid(clean, s.layout, s.omega_deg);
  ASSERT_TRUE(nominal);
  const int trials = 2000;
  double sum_b = 0, sum_bb = 0, sum_g = 0, sum_gg = 0, sum_s0sq = 0;
  int layout_fail = 0;
  for (int t = 0; t < trials; ++t) {
    auto fit = fit_rigid(noisy(clean, rng), s.layout, s.omega_deg);
    ASSERT_TRUE(fit) << fit.error().message;
    const double db = fit->attitude.beta_deg - s.truth.beta_deg;
    const double dg = fit->attitude.gamma_deg - s.truth.gamma_deg;
    sum_b += db;
    sum_bb += db * db;
    sum_g += dg;
    sum_gg += dg * dg;
    sum_s0sq += fit->sigma0 * fit->sigma0;
    layout_fail += fit->layout_ok ? 0 : 1;
  }
  const double sd_b = std::sqrt((sum_bb - sum_b * sum_b / trials) / (trials - 1));
  const double sd_g = std::sqrt((sum_gg - sum_g * sum_g / trials) / (trials - 1));
  EXPECT_NEAR(sd_b / nominal->sigma.beta_deg, 1.0, 0.06);
  EXPECT_NEAR(sd_g / nominal->sigma.gamma_deg, 1.0, 0.06);
  EXPECT_NEAR(sum_s0sq / trials, 1.0, 0.06);
  // 10 distances checked at 3 sigma: a few percent of trials flag at most.
  EXPECT_LT(layout_fail, trials / 10);
}

TEST(GeometryRigidFit, LayoutCheckFindsAWrongLayoutDistance) {
  // The paper's eq. 9 control cannot see this (it is an identity); the layout check does.
  auto wrong = kTv1Layout;
  wrong[2].p_m = {0.0, 0.23, 0.0};  // 3 cm longer than the bracket really is
  auto fit = fit_rigid(reduced(testing::tv1_observations()), wrong, 0.0);
  ASSERT_TRUE(fit);
  EXPECT_FALSE(fit->layout_ok);
  EXPECT_GT(fit->sigma0, 3.0);
  const auto bad = std::count_if(fit->layout_check.begin(), fit->layout_check.end(),
                                 [](const DistanceCheck& c) { return !c.ok; });
  EXPECT_GE(bad, 1);
  const auto p13 =
      std::find_if(fit->layout_check.begin(), fit->layout_check.end(),
                   [](const DistanceCheck& c) { return c.from == "P1" && c.to == "P3"; });
  ASSERT_NE(p13, fit->layout_check.end());
  EXPECT_NEAR(p13->diff_m, -0.03, 1e-6);
  EXPECT_FALSE(p13->ok);
}

TEST(GeometryRigidFit, ThreePrismsAgreeWithPaperMethodWhenNoiseFree) {
  std::mt19937_64 rng(3);
  for (int t = 0; t < 50; ++t) {
    const auto s = testing::random_scenario(rng);
    const auto red = reduced(testing::observe(s, 0));
    auto paper = solve_attitude(red, s.omega_deg);
    auto fit = fit_rigid(red, s.layout, s.omega_deg);
    ASSERT_TRUE(paper && fit);
    EXPECT_NEAR(paper->attitude.beta_deg, fit->attitude.beta_deg, 1e-9);
    EXPECT_NEAR(paper->attitude.gamma_deg, fit->attitude.gamma_deg, 1e-9);
  }
}

}  // namespace
}  // namespace plumb::model
