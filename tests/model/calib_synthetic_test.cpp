// SPDX-License-Identifier: Apache-2.0
// Calibration estimator on synthetic sessions: honest standard errors over 200 seeds.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "plumb/model/calibration.hpp"

namespace plumb::model {
namespace {

constexpr double kRadPerDeg = std::numbers::pi / 180.0;

// Truth used by every seed (calibration.hpp definitions): yaw of the sensor relative to the
// platform psi (clockwise), zero offsets added to pitch and roll.
constexpr double kTrueYawDeg = -1.5;
constexpr double kTrueOffsetPitchDeg = 0.08;
constexpr double kTrueOffsetRollDeg = -0.15;

// Forward model written independently of the estimator: the platform attitude gives the
// platform axis sines t = (-sin b, cos b sin g) (conventions.md §4); the sensor sees
// s = R2(psi)^T t - k with k = (sin(-k_beta), sin(k_gamma)) (calibration.hpp: t = R2(psi)(s+k),
// k_beta = -k_x); its pitch/roll are b_m = -asin(s_x), g_m = asin(s_y / cos b_m).
CalibrationSession make_session(double beta_g_deg, double gamma_g_deg) {
  const double b = beta_g_deg * kRadPerDeg, g = gamma_g_deg * kRadPerDeg;
  const double tx = -std::sin(b), ty = std::cos(b) * std::sin(g);
  const double psi = kTrueYawDeg * kRadPerDeg;
  const double c = std::cos(psi), sn = std::sin(psi);
  const double kx = std::sin(-kTrueOffsetPitchDeg * kRadPerDeg);
  const double ky = std::sin(kTrueOffsetRollDeg * kRadPerDeg);
  const double sx = c * tx + sn * ty - kx;  // R2(psi)^T = [[c, s], [-s, c]]
  const double sy = -sn * tx + c * ty - ky;
  const double bm = -std::asin(sx);
  const double gm = std::asin(sy / std::cos(bm));
  CalibrationSession s;
  s.measured_pitch_deg = bm / kRadPerDeg;
  s.measured_roll_deg = gm / kRadPerDeg;
  s.geodetic_pitch_deg = beta_g_deg;
  s.geodetic_roll_deg = gamma_g_deg;
  return s;
}

struct Coverage {
  int inside = 0;
  int total = 0;
  double sum_se[3] = {0, 0, 0};
  double sum_err2[3] = {0, 0, 0};
};

void run_seeds(bool weighted, Coverage* cov) {
  constexpr int kSeeds = 200;
  constexpr int kSessions = 10;
  // docs/geodesy.md: ~0.04 deg geodetic scatter. Weighted runs give every session its own
  // geodetic sigma (0.015-0.06 deg, as for different sight lengths) and state it.
  const double sigma_meas_deg = 0.01;
  for (int seed = 1; seed <= kSeeds; ++seed) {
    std::mt19937_64 rng(static_cast<std::uint64_t>(seed));
    std::uniform_real_distribution<double> tilt(-2.0, 2.0);
    std::uniform_real_distribution<double> sigma_pick(0.015, 0.06);
    std::normal_distribution<double> n_std(0.0, 1.0), n_meas(0.0, sigma_meas_deg);
    std::vector<CalibrationSession> sessions;
    for (int i = 0; i < kSessions; ++i) {
      CalibrationSession s = make_session(tilt(rng), tilt(rng));
      s.id = std::to_string(i + 1);
      const double sigma_geo_deg = weighted ? sigma_pick(rng) : 0.03;
      s.geodetic_pitch_deg += sigma_geo_deg * n_std(rng);
      s.geodetic_roll_deg += sigma_geo_deg * n_std(rng);
      s.measured_pitch_deg += n_meas(rng);
      s.measured_roll_deg += n_meas(rng);
      if (weighted) {
        s.geodetic_pitch_sigma_deg = sigma_geo_deg;
        s.geodetic_roll_sigma_deg = sigma_geo_deg;
        s.measured_pitch_std_deg = sigma_meas_deg;
        s.measured_roll_std_deg = sigma_meas_deg;
      }
      sessions.push_back(s);
    }
    const auto rep = estimate_calibration(sessions);
    ASSERT_TRUE(rep.has_value()) << rep.error().message;
    const auto& m = rep->mounting;
    ASSERT_TRUE(m.yaw_estimable) << "seed " << seed << ": " << m.yaw_not_estimable_reason;
    const double est[3] = {*m.yaw_deg, m.offset_pitch_deg, m.offset_roll_deg};
    const double se[3] = {*m.yaw_se_deg, m.offset_pitch_se_deg, m.offset_roll_se_deg};
    const double truth[3] = {kTrueYawDeg, kTrueOffsetPitchDeg, kTrueOffsetRollDeg};
    for (int j = 0; j < 3; ++j) {
      const double err = est[j] - truth[j];
      cov->total += 1;
      if (std::fabs(err) <= 1.96 * se[j]) cov->inside += 1;
      cov->sum_se[j] += se[j];
      cov->sum_err2[j] += err * err;
    }
  }
}

void check(const Coverage& c, const char* label) {
  const double frac = static_cast<double>(c.inside) / c.total;
  std::printf("%s: coverage %.4f of %d\n", label, frac, c.total);  // test diagnostics only
  EXPECT_GE(frac, 0.90) << label;
  EXPECT_LE(frac, 0.99) << label;
  const char* names[3] = {"yaw", "offset_pitch", "offset_roll"};
  for (int j = 0; j < 3; ++j) {
    const double mean_se = c.sum_se[j] / 200.0;
    const double rms = std::sqrt(c.sum_err2[j] / 200.0);
    std::printf("%s: %s mean SE %.5f deg, RMS error %.5f deg, ratio %.3f\n", label, names[j],
                mean_se, rms, mean_se / rms);
    EXPECT_NEAR(mean_se / rms, 1.0, 0.2) << label << " " << names[j];
  }
}

TEST(CalibSynthetic, WeightedStandardErrorsAreHonest) {
  Coverage c;
  run_seeds(true, &c);
  check(c, "weighted");
}

TEST(CalibSynthetic, UnweightedStandardErrorsAreHonest) {
  Coverage c;
  run_seeds(false, &c);
  check(c, "unweighted");
}

TEST(CalibSynthetic, NoiseFreeRecoveryIsExact) {
  std::vector<CalibrationSession> sessions;
  const double tilts[][2] = {{-1.0, 0.5}, {0.8, -1.5}, {1.9, 1.2}, {-0.3, -2.0}, {0.1, 0.2}};
  for (const auto& t : tilts) sessions.push_back(make_session(t[0], t[1]));
  const auto rep = estimate_calibration(sessions);
  ASSERT_TRUE(rep.has_value());
  ASSERT_TRUE(rep->mounting.yaw_estimable);
  EXPECT_NEAR(*rep->mounting.yaw_deg, kTrueYawDeg, 1e-9);
  EXPECT_NEAR(rep->mounting.offset_pitch_deg, kTrueOffsetPitchDeg, 1e-9);
  EXPECT_NEAR(rep->mounting.offset_roll_deg, kTrueOffsetRollDeg, 1e-9);
  EXPECT_LT(*rep->mounting.yaw_p_value, 1e-6);
}

}  // namespace
}  // namespace plumb::model
