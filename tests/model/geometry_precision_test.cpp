// SPDX-License-Identifier: Apache-2.0
// Tests of the attitude precision: TV1 sigmas, Jacobian vs Monte Carlo vs closed forms, planner.
#include <gtest/gtest.h>

#include <cmath>

#include "geometry_test_util.hpp"
#include "plumb/model/plan.hpp"
#include "plumb/model/precision.hpp"
#include "plumb/units.hpp"

namespace plumb::model {
namespace {

using testing::reduced;
using testing::tv1_observations;

TEST(GeometryPrecision, Tv1FirstOrderSigmas) {
  // docs/geodesy.md TV1: 1-sigma with 2" and 2 mm + 2 ppm (the default InstrumentPrecision).
  auto sig = propagate_first_order(reduced(tv1_observations()), 0.0);
  ASSERT_TRUE(sig) << sig.error().message;
  EXPECT_NEAR(sig->alpha_deg, 0.2818, 0.00005);
  EXPECT_NEAR(sig->beta_deg, 0.0594, 0.00005);
  EXPECT_NEAR(sig->gamma_deg, 0.0558, 0.00005);
  RecordProperty("sigma_alpha_deg", std::to_string(sig->alpha_deg));
  RecordProperty("sigma_beta_deg", std::to_string(sig->beta_deg));
  RecordProperty("sigma_gamma_deg", std::to_string(sig->gamma_deg));
  // Covariance symmetric, diagonal = sigma^2.
  EXPECT_DOUBLE_EQ(sig->covariance_deg2[0][1], sig->covariance_deg2[1][0]);
  EXPECT_NEAR(sig->covariance_deg2[1][1], sig->beta_deg * sig->beta_deg, 1e-15);
}

TEST(GeometryPrecision, SigmaScalesWithInstrument) {
  const auto obs = reduced(tv1_observations());
  auto base = propagate_first_order(obs, 0.0);
  InstrumentPrecision doubled{4.0, 4.0, 4.0};
  auto twice = propagate_first_order(obs, 0.0, doubled);
  ASSERT_TRUE(base && twice);
  EXPECT_NEAR(twice->beta_deg / base->beta_deg, 2.0, 1e-6);
  // Averaging face I and face II halves the variance.
  auto both = tv1_observations();
  for (auto o : tv1_observations()) {
    o.hz_deg = units::wrap_360_deg(o.hz_deg + 180.0);
    o.v_deg = 360.0 - o.v_deg;
    both.push_back(o);
  }
  auto avg = propagate_first_order(reduced(both), 0.0);
  ASSERT_TRUE(avg);
  EXPECT_NEAR(avg->gamma_deg * std::sqrt(2.0), base->gamma_deg, 1e-6);
}

TEST(GeometryPrecision, PointCovarianceMatchesEq3Jacobian) {
  // Level sight along N: the along-sight variance is sigma_s^2, across D^2 sigma_Hz^2, vertical
  // D^2 sigma_V^2 (all 2", 2 mm + 2 ppm).
  ReducedObservation o{"P1", 0.0, 90.0, 100.0, 1, 0, std::nullopt, 0, 0, 0};
  const Mat3 c = point_covariance_m2(o, {}, 0.0);
  const double sa = units::arcsec_to_rad(2.0) * 100.0;
  EXPECT_NEAR(c[0][0], std::pow(2.2e-3, 2), 1e-15);
  EXPECT_NEAR(c[1][1], sa * sa, 1e-15);
  EXPECT_NEAR(c[2][2], sa * sa, 1e-15);
  EXPECT_NEAR(c[0][1], 0.0, 1e-18);
}

TEST(GeometryPrecision, JacobianAgreesWithMonteCarloAt10m) {
  // Planner geometry, D = 10 m, S = 0.2 m: about 0.040 deg for pitch and roll (docs/geodesy.md).
  const auto obs = reduced(plan_observations(10.0, 0.2));
  auto jac = propagate_first_order(obs, 0.0);
  ASSERT_TRUE(jac) << jac.error().message;
  auto mc = monte_carlo(obs, 0.0, {}, 10000, 42);
  ASSERT_TRUE(mc) << mc.error().message;
  EXPECT_EQ(mc->failures, 0u);
  EXPECT_NEAR(jac->beta_deg, 0.040, 0.002);
  EXPECT_NEAR(jac->gamma_deg, 0.040, 0.002);
  EXPECT_NEAR(mc->sigma.alpha_deg / jac->alpha_deg, 1.0, 0.03);
  EXPECT_NEAR(mc->sigma.beta_deg / jac->beta_deg, 1.0, 0.03);
  EXPECT_NEAR(mc->sigma.gamma_deg / jac->gamma_deg, 1.0, 0.03);
  RecordProperty("jac_beta_deg", std::to_string(jac->beta_deg));
  RecordProperty("mc_beta_deg", std::to_string(mc->sigma.beta_deg));
  RecordProperty("jac_gamma_deg", std::to_string(jac->gamma_deg));
  RecordProperty("mc_gamma_deg", std::to_string(mc->sigma.gamma_deg));
  // Seeded: the same seed repeats exactly, another seed differs.
  auto again = monte_carlo(obs, 0.0, {}, 10000, 42);
  auto other = monte_carlo(obs, 0.0, {}, 10000, 43);
  ASSERT_TRUE(again && other);
  EXPECT_EQ(again->sigma.beta_deg, mc->sigma.beta_deg);
  EXPECT_NE(other->sigma.beta_deg, mc->sigma.beta_deg);
}

TEST(GeometryPrecision, JacobianAgreesWithMonteCarloOnTv1) {
  const auto obs = reduced(tv1_observations());
  auto jac = propagate_first_order(obs, 0.0);
  auto mc = monte_carlo(obs, 0.0, {}, 10000, 7);
  ASSERT_TRUE(jac && mc);
  EXPECT_NEAR(mc->sigma.alpha_deg / jac->alpha_deg, 1.0, 0.03);
  EXPECT_NEAR(mc->sigma.beta_deg / jac->beta_deg, 1.0, 0.03);
  EXPECT_NEAR(mc->sigma.gamma_deg / jac->gamma_deg, 1.0, 0.03);
  // Unbiased to first order: the mean is within 4 standard errors of the truth.
  EXPECT_NEAR(mc->mean.beta_deg, testing::kTv1BetaDeg, 4.0 * jac->beta_deg / 100.0);
}

TEST(GeometryPrecision, ClosedFormsMatchJacobianForLevelSights) {
  // docs/geodesy.md: within 4 % while S <= 0.1 D (right angle layout, level sights); the planner's
  // symmetric layout does better (~1 %).
  for (double d_m : {5.0, 10.0, 50.0, 150.0}) {
    for (double frac : {0.005, 0.02, 0.1}) {
      const double s_m = frac * d_m;
      const auto obs = reduced(plan_observations(d_m, s_m));
      auto jac = propagate_first_order(obs, 0.0);
      ASSERT_TRUE(jac);
      const LevelSightSigma cf = level_sight_sigma(obs[0], obs[1], obs[2], {});
      EXPECT_NEAR(cf.beta_deg / jac->beta_deg, 1.0, 0.01) << d_m << " " << s_m;
      EXPECT_NEAR(cf.gamma_deg / jac->gamma_deg, 1.0, 0.01) << d_m << " " << s_m;
      auto pt = plan_point(d_m, s_m);
      ASSERT_TRUE(pt);
      EXPECT_NEAR(pt->approx_deg / jac->beta_deg, 1.0, 0.02) << d_m << " " << s_m;
      EXPECT_NEAR(pt->approx_deg / jac->gamma_deg, 1.0, 0.02) << d_m << " " << s_m;
    }
  }
}

TEST(GeometryPrecision, PlannerMinimumSpacingFor001DegAt10m) {
  auto ms = min_spacing(10.0, 0.01);
  ASSERT_TRUE(ms) << ms.error().message;
  EXPECT_NEAR(ms->spacing_m / 0.79, 1.0, 0.03);
  EXPECT_NEAR(ms->approx_m / 0.79, 1.0, 0.03);
  RecordProperty("min_spacing_m", std::to_string(ms->spacing_m));
  // At the answer the planner's sigma meets the target, and just below it does not.
  auto at = plan_point(10.0, ms->spacing_m);
  auto below = plan_point(10.0, 0.99 * ms->spacing_m);
  ASSERT_TRUE(at && below);
  EXPECT_LE(std::max(at->sigma_beta_deg, at->sigma_gamma_deg), 0.01 * (1 + 1e-6));
  EXPECT_GT(std::max(below->sigma_beta_deg, below->sigma_gamma_deg), 0.01);
  // docs/geodesy.md: S >= 0.079 D scales with D.
  auto far = min_spacing(50.0, 0.01);
  ASSERT_TRUE(far);
  EXPECT_NEAR(far->spacing_m / 50.0, 0.079, 0.079 * 0.03);
}

TEST(GeometryPrecision, PlannerGridIsMonotonic) {
  const double d[] = {5.0, 10.0, 20.0};
  const double s[] = {0.1, 0.2, 0.5, 1.0};
  auto grid = plan_grid(d, s);
  ASSERT_TRUE(grid);
  ASSERT_EQ(grid->size(), 12u);
  for (std::size_t i = 0; i < grid->size(); ++i) {
    const auto& p = (*grid)[i];
    if (i % 4 != 0) {
      EXPECT_LT(p.sigma_beta_deg, (*grid)[i - 1].sigma_beta_deg);  // larger S
    }
    if (i >= 4) {
      EXPECT_GT(p.sigma_beta_deg, (*grid)[i - 4].sigma_beta_deg);  // larger D
    }
  }
}

TEST(GeometryPrecision, PlannerErrors) {
  EXPECT_EQ(min_spacing(10.0, 1e-6).error().code, GeometryErrc::spacing_too_small);
  EXPECT_EQ(min_spacing(10.0, -1.0).error().code, GeometryErrc::invalid_argument);
  EXPECT_EQ(plan_point(-10.0, 0.2).error().code, GeometryErrc::non_positive_distance);
  EXPECT_EQ(plan_point(10.0, 6.0).error().code, GeometryErrc::invalid_argument);
  EXPECT_EQ(plan_point(NAN, 0.2).error().code, GeometryErrc::non_finite_value);
  EXPECT_EQ(propagate_first_order(reduced(tv1_observations()), 0.0, {-1.0, 2.0, 2.0}).error().code,
            GeometryErrc::invalid_precision);
  EXPECT_EQ(monte_carlo(reduced(tv1_observations()), 0.0, {}, 1, 1).error().code,
            GeometryErrc::invalid_argument);
}

}  // namespace
}  // namespace plumb::model
