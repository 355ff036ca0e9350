// SPDX-License-Identifier: Apache-2.0
// Temperature coefficients in the estimator (calibration.hpp TemperatureFit,
// docs/calibration.md §8): recovered with a significant F-test when the sessions span enough
// temperature, a non-significant F-test without drift, and "not estimated" with the reason
// otherwise.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "plumb/model/calibration.hpp"
#include "plumb/units.hpp"

namespace plumb::model {
namespace {

struct Drift {
  double yaw_deg = 0.4, kx_deg = 0.05, ky_deg = -0.1;
  double cx_deg_per_c = 0.0, cy_deg_per_c = 0.0;
  double t_ref_c = 15.0;
};

// Sessions whose raw readings follow t = R2(psi) (s - c (T - T_ref) + k) (sine space), with
// Gaussian noise on the geodetic side.
std::vector<CalibrationSession> sessions(const Drift& d, std::size_t n, double t_span_c,
                                         double noise_deg, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> tilt(-2.0, 2.0), u01(0.0, 1.0);
  std::vector<CalibrationSession> out;
  const double p = units::deg_to_rad(d.yaw_deg);
  for (std::size_t i = 0; i < n; ++i) {
    CalibrationSession s;
    s.id = std::to_string(i + 1);
    const double bg = tilt(rng), gg = tilt(rng);
    const double temp = d.t_ref_c - t_span_c / 2 + t_span_c * u01(rng);
    const double b = units::deg_to_rad(bg), gm = units::deg_to_rad(gg);
    const double tx = -std::sin(b), ty = std::cos(b) * std::sin(gm);
    const double dt = temp - d.t_ref_c;
    const double sx = std::cos(p) * tx + std::sin(p) * ty - std::sin(units::deg_to_rad(d.kx_deg)) +
                      units::deg_to_rad(d.cx_deg_per_c) * dt;
    const double sy = -std::sin(p) * tx + std::cos(p) * ty - std::sin(units::deg_to_rad(d.ky_deg)) +
                      units::deg_to_rad(d.cy_deg_per_c) * dt;
    const double bm = -std::asin(sx);
    s.measured_pitch_deg = units::rad_to_deg(bm);
    s.measured_roll_deg = units::rad_to_deg(std::asin(sy / std::cos(bm)));
    s.geodetic_pitch_deg = bg + noise_deg * g(rng);
    s.geodetic_roll_deg = gg + noise_deg * g(rng);
    s.temperature_c = temp;
    out.push_back(s);
  }
  return out;
}

TEST(CalibTemperature, RecoversADriftOverAWideSpan) {
  Drift d;
  d.cx_deg_per_c = 0.002;
  d.cy_deg_per_c = -0.0015;
  auto rep = estimate_calibration(sessions(d, 14, 25.0, 0.005, 11));
  ASSERT_TRUE(rep.has_value()) << rep.error().message;
  const TemperatureFit& t = rep->temperature;
  ASSERT_TRUE(t.estimated) << t.not_estimated_reason;
  EXPECT_TRUE(t.with_yaw);
  EXPECT_TRUE(t.significant);
  EXPECT_LT(*t.p_value, 1e-6);
  EXPECT_EQ(t.dof, 2 * 14 - 5);
  EXPECT_NEAR(*t.coeff_x_deg_per_c, 0.002, 4 * *t.coeff_x_se_deg_per_c);
  EXPECT_NEAR(*t.coeff_y_deg_per_c, -0.0015, 4 * *t.coeff_y_se_deg_per_c);
  EXPECT_LT(*t.coeff_x_se_deg_per_c, 0.0005);
  EXPECT_NE(rep->recommendation.find("temp_coeff_x_deg_per_c"), std::string::npos)
      << rep->recommendation;
}

TEST(CalibTemperature, NoDriftIsNotSignificantMostOfTheTime) {
  // Under the null hypothesis p is uniform: at alpha 0.05 about 5 % of seeds reject.
  int rejections = 0;
  constexpr int kRuns = 200;
  for (int seed = 0; seed < kRuns; ++seed) {
    auto rep = estimate_calibration(sessions(Drift{}, 14, 20.0, 0.005, 1000 + seed));
    ASSERT_TRUE(rep.has_value());
    ASSERT_TRUE(rep->temperature.estimated);
    rejections += rep->temperature.significant;
  }
  EXPECT_GE(rejections, 2);
  EXPECT_LE(rejections, 20);  // 5 % of 200 = 10, binomial sd 3.1
}

TEST(CalibTemperature, SaysWhyItDidNotEstimate) {
  Drift d;
  auto narrow = estimate_calibration(sessions(d, 14, 2.0, 0.005, 3));
  ASSERT_TRUE(narrow.has_value());
  EXPECT_FALSE(narrow->temperature.estimated);
  EXPECT_NE(narrow->temperature.not_estimated_reason.find("span only"), std::string::npos)
      << narrow->temperature.not_estimated_reason;
  EXPECT_NE(narrow->recommendation.find("Temperature coefficients not estimated"),
            std::string::npos);

  auto s = sessions(d, 14, 20.0, 0.005, 4);
  for (auto& x : s) x.temperature_c.reset();
  auto none = estimate_calibration(s);
  ASSERT_TRUE(none.has_value());
  EXPECT_FALSE(none->temperature.estimated);
  EXPECT_NE(none->temperature.not_estimated_reason.find("no temperature"), std::string::npos);

  s = sessions(d, 14, 20.0, 0.005, 5);
  s[3].temperature_c.reset();
  auto some = estimate_calibration(s);
  ASSERT_TRUE(some.has_value());
  EXPECT_FALSE(some->temperature.estimated);
  EXPECT_NE(some->temperature.not_estimated_reason.find("not every session"), std::string::npos);

  auto few = estimate_calibration(sessions(d, 2, 20.0, 0.005, 6));
  ASSERT_TRUE(few.has_value());
  EXPECT_FALSE(few->temperature.estimated);
}

}  // namespace
}  // namespace plumb::model
