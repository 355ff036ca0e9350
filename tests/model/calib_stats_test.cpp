// SPDX-License-Identifier: Apache-2.0
// Calibration estimator: special functions, outlier screen, yaw estimability, input errors.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "plumb/model/calibration.hpp"

namespace plumb::model {
namespace {

TEST(CalibStats, IncompleteBetaClosedForms) {
  // I_x(1,1) = x; I_x(a,1) = x^a; I_x(1,b) = 1 - (1-x)^b (A&S 26.5.1 with B(a,1) = 1/a).
  for (double x : {0.0, 0.1, 0.37, 0.5, 0.93, 1.0}) {
    EXPECT_NEAR(regularized_incomplete_beta(1, 1, x), x, 1e-13);
    EXPECT_NEAR(regularized_incomplete_beta(3.5, 1, x), std::pow(x, 3.5), 1e-13);
    EXPECT_NEAR(regularized_incomplete_beta(1, 4.25, x), 1 - std::pow(1 - x, 4.25), 1e-13);
  }
  // Symmetry I_x(a,b) = 1 - I_{1-x}(b,a).
  EXPECT_NEAR(regularized_incomplete_beta(2.5, 7, 0.3),
              1 - regularized_incomplete_beta(7, 2.5, 0.7), 1e-14);
  // I_0.5(a, a) = 0.5.
  EXPECT_NEAR(regularized_incomplete_beta(12.5, 12.5, 0.5), 0.5, 1e-14);
  EXPECT_TRUE(std::isnan(regularized_incomplete_beta(-1, 1, 0.5)));
  EXPECT_TRUE(std::isnan(regularized_incomplete_beta(1, 1, 1.5)));
}

TEST(CalibStats, FDistributionAgainstClosedFormAndTables) {
  // d1 = 2: P(F > x) = (1 + 2x/d2)^(-d2/2) exactly.
  for (double d2 : {3.0, 10.0, 25.0}) {
    for (double x : {0.2, 1.0, 3.0, 8.0}) {
      EXPECT_NEAR(f_distribution_sf(x, 2, d2), std::pow(1 + 2 * x / d2, -d2 / 2), 1e-12);
      EXPECT_NEAR(f_distribution_cdf(x, 2, d2) + f_distribution_sf(x, 2, d2), 1.0, 1e-14);
    }
  }
  // Critical values from printed F tables (e.g. NIST/SEMATECH e-Handbook 1.3.6.7.3).
  EXPECT_NEAR(f_distribution_cdf(4.242, 1, 25), 0.95, 1e-4);
  EXPECT_NEAR(f_distribution_cdf(4.965, 1, 10), 0.95, 1e-4);
  EXPECT_NEAR(f_distribution_cdf(7.770, 1, 25), 0.99, 1e-4);
  EXPECT_NEAR(f_distribution_cdf(3.098, 3, 20), 0.95, 1e-4);
  EXPECT_EQ(f_distribution_cdf(0.0, 1, 5), 0.0);
  EXPECT_EQ(f_distribution_sf(-1.0, 1, 5), 1.0);
}

// Sessions on a 2-D pattern of tilts with a constant offset and small deterministic noise.
std::vector<CalibrationSession> pattern(int n, double spread_deg, bool one_direction) {
  std::vector<CalibrationSession> out;
  for (int i = 0; i < n; ++i) {
    CalibrationSession s;
    s.id = "s" + std::to_string(i + 1);
    const double a = 2.399963 * i;  // golden-angle spiral: every direction
    const double r = spread_deg * std::sqrt((i + 0.5) / n);
    s.measured_pitch_deg = -1.0 + r * std::cos(a);
    s.measured_roll_deg = one_direction ? -1.0 + r * std::cos(a) : 0.5 + r * std::sin(a);
    // "Noise": +-0.03 deg alternating pattern, different per axis.
    const double e1 = 0.03 * std::sin(1.7 * i + 0.3), e2 = 0.03 * std::cos(2.3 * i + 1.1);
    s.geodetic_pitch_deg = s.measured_pitch_deg + 0.1 + e1;
    s.geodetic_roll_deg = s.measured_roll_deg - 0.2 + e2;
    out.push_back(s);
  }
  return out;
}

TEST(CalibStats, OneTiltIsNotEstimable) {
  // All sessions at (nearly) one tilt: spread 0.01 deg, noise 0.03 deg.
  const auto sessions = pattern(8, 0.01, false);
  const auto rep = estimate_calibration(sessions);
  ASSERT_TRUE(rep.has_value());
  EXPECT_FALSE(rep->mounting.yaw_estimable);
  EXPECT_FALSE(rep->mounting.yaw_deg.has_value());
  EXPECT_FALSE(rep->mounting.yaw_p_value.has_value());
  EXPECT_FALSE(rep->mounting.yaw_significant);
  EXPECT_NE(rep->mounting.yaw_not_estimable_reason.find("one tilt direction"), std::string::npos);
  EXPECT_EQ(rep->recommended, CalibrationModelKind::additive);
  EXPECT_NE(rep->recommendation.find("could not be checked"), std::string::npos);
  // Offsets then come from the psi = 0 fit: close to the additive means.
  EXPECT_NEAR(rep->mounting.offset_pitch_deg, rep->additive.pitch.mean_deg, 1e-3);
  EXPECT_NEAR(rep->mounting.offset_roll_deg, rep->additive.roll.mean_deg, 1e-3);
}

TEST(CalibStats, OneDirectionLineIsNotEstimable) {
  // Tilts spread by 1 deg but all along one line (pitch = roll): one tilt direction.
  const auto rep = estimate_calibration(pattern(10, 1.0, true));
  ASSERT_TRUE(rep.has_value());
  EXPECT_FALSE(rep->mounting.yaw_estimable);
  EXPECT_GT(rep->mounting.spread_max_deg, 0.3);
  EXPECT_LT(rep->mounting.spread_min_deg, 1e-9);
}

TEST(CalibStats, SpreadInTwoDirectionsWithoutYawIsNotSignificant) {
  const auto rep = estimate_calibration(pattern(12, 2.0, false));
  ASSERT_TRUE(rep.has_value());
  ASSERT_TRUE(rep->mounting.yaw_estimable) << rep->mounting.yaw_not_estimable_reason;
  EXPECT_GT(*rep->mounting.yaw_p_value, 0.05);
  EXPECT_FALSE(rep->mounting.yaw_significant);
  EXPECT_EQ(rep->recommended, CalibrationModelKind::additive);
  EXPECT_NE(rep->recommendation.find("not significant"), std::string::npos);
}

TEST(CalibStats, GrossErrorIsReportedNotSilentlyDropped) {
  auto sessions = pattern(12, 2.0, false);
  sessions[4].geodetic_pitch_deg += 0.5;  // a blunder in one survey
  const auto rep = estimate_calibration(sessions);
  ASSERT_TRUE(rep.has_value());
  ASSERT_EQ(rep->additive.pitch.outliers.size(), 1u);
  EXPECT_EQ(rep->additive.pitch.outliers[0], 4u);
  EXPECT_TRUE(rep->additive.roll.outliers.empty());
  EXPECT_EQ(rep->additive.pitch.n, 11u);
  EXPECT_EQ(rep->additive.roll.n, 12u);
  EXPECT_TRUE(rep->residuals[4].additive_pitch_outlier);
  EXPECT_NEAR(rep->additive.pitch.mean_deg, 0.1, 0.02);  // blunder excluded
  EXPECT_NEAR(rep->additive.pitch.mean_all_deg, rep->additive.pitch.mean_deg + 0.5 / 12, 0.01);
  ASSERT_EQ(rep->mounting.outliers.size(), 1u);
  EXPECT_EQ(rep->mounting.outliers[0], 4u);
  EXPECT_TRUE(rep->residuals[4].mounting_outlier);
  EXPECT_NE(rep->recommendation.find("s5"), std::string::npos);
}

TEST(CalibStats, InputErrors) {
  EXPECT_FALSE(estimate_calibration(pattern(1, 1.0, false)).has_value());
  auto s = pattern(5, 1.0, false);
  s[2].geodetic_roll_sigma_deg = 0.03;  // only one session has a sigma
  const auto r = estimate_calibration(s);
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, Errc::invalid_argument);
  auto z = pattern(5, 1.0, false);
  for (auto& x : z) x.geodetic_pitch_sigma_deg = 0.0;
  for (auto& x : z) x.geodetic_roll_sigma_deg = 0.02;
  EXPECT_FALSE(estimate_calibration(z).has_value());  // zero total sigma on pitch
  auto nan = pattern(5, 1.0, false);
  nan[0].measured_roll_deg = std::nan("");
  EXPECT_FALSE(estimate_calibration(nan).has_value());
}

TEST(CalibStats, TwoSessionsGiveAdditiveOnly) {
  const auto rep = estimate_calibration(pattern(2, 1.0, false));
  ASSERT_TRUE(rep.has_value());
  EXPECT_EQ(rep->additive.pitch.n, 2u);
  EXPECT_FALSE(rep->additive.screened);
  EXPECT_FALSE(rep->mounting.yaw_estimable);
  EXPECT_EQ(rep->recommended, CalibrationModelKind::additive);
}

}  // namespace
}  // namespace plumb::model
