// SPDX-License-Identifier: Apache-2.0
// Calibration estimator against the paper's Table 1 (docs/geodesy.md, "Table 1 of the paper").
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "plumb/model/calibration.hpp"

namespace plumb::model {
namespace {

// Reads examples/calib/table1.csv (the committed copy the README demo uses), so the test
// checks the file as well as the estimator. '#' lines are comments; the first other line is
// the header.
std::vector<CalibrationSession> load_table1() {
  std::ifstream in(std::string(PLUMB_SOURCE_DIR) + "/examples/calib/table1.csv");
  EXPECT_TRUE(in.good());
  std::vector<CalibrationSession> out;
  std::string line;
  bool header = true;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (header) {
      EXPECT_EQ(line,
                "session,measured_pitch_deg,measured_roll_deg,geodetic_pitch_deg,"
                "geodetic_roll_deg");
      header = false;
      continue;
    }
    std::stringstream ss(line);
    std::string cell;
    std::vector<std::string> cells;
    while (std::getline(ss, cell, ',')) cells.push_back(cell);
    EXPECT_EQ(cells.size(), 5u);
    CalibrationSession s;
    s.id = cells[0];
    s.measured_pitch_deg = std::stod(cells[1]);
    s.measured_roll_deg = std::stod(cells[2]);
    s.geodetic_pitch_deg = std::stod(cells[3]);
    s.geodetic_roll_deg = std::stod(cells[4]);
    out.push_back(s);
  }
  return out;
}

TEST(CalibTable1, AdditiveReproducesThePaper) {
  const auto sessions = load_table1();
  ASSERT_EQ(sessions.size(), 14u);
  const auto rep = estimate_calibration(sessions);
  ASSERT_TRUE(rep.has_value()) << rep.error().message;
  const auto& a = rep->additive;
  // Paper: pitch mean 0.0978, STD 0.0343 (0.03436 recomputed, docs/geodesy.md); roll mean
  // -0.2199, STD 0.0403 (sample STD, erratum 13); SE 0.009 and 0.011; n 14.
  EXPECT_NEAR(a.pitch.mean_deg, 0.0978, 5e-5);
  EXPECT_NEAR(a.pitch.std_deg, 0.03436, 5e-5);
  EXPECT_NEAR(a.pitch.std_deg, 0.0343, 1e-4);  // as printed
  EXPECT_NEAR(a.roll.mean_deg, -0.2199, 5e-5);
  EXPECT_NEAR(a.roll.std_deg, 0.0403, 5e-5);
  EXPECT_NEAR(a.pitch.se_deg, 0.009, 5e-4);
  EXPECT_NEAR(a.roll.se_deg, 0.011, 5e-4);
  EXPECT_EQ(a.pitch.n, 14u);
  EXPECT_EQ(a.roll.n, 14u);
  EXPECT_TRUE(a.screened);
  EXPECT_TRUE(a.pitch.outliers.empty());
  EXPECT_TRUE(a.roll.outliers.empty());
  // docs/geodesy.md: the pitch differences correlate with the measured roll, r = -0.72.
  EXPECT_NEAR(a.r_dpitch_roll, -0.72, 5e-3);
}

TEST(CalibTable1, MountingModelFindsTheYaw) {
  const auto sessions = load_table1();
  const auto rep = estimate_calibration(sessions);
  ASSERT_TRUE(rep.has_value()) << rep.error().message;
  const auto& m = rep->mounting;
  // Table 1 spreads over ~1.2 deg of pitch and ~3 deg of roll: psi is estimable.
  ASSERT_TRUE(m.yaw_estimable) << m.yaw_not_estimable_reason;
  ASSERT_TRUE(m.yaw_deg.has_value());
  // Independent check (plain-python Gauss-Newton of the same model, recorded here):
  // psi = -1.4071 deg, SE 0.5087 deg, k_x = -0.06061 deg, k_y = -0.19836 deg,
  // RSS_0 = 1.11176e-05, RSS_1 = 8.53020e-06 (sine units^2), F = 7.583 with (1, 25) dof.
  EXPECT_NEAR(*m.yaw_deg, -1.4071, 1e-3);
  EXPECT_NEAR(*m.yaw_se_deg, 0.5087, 1e-3);
  EXPECT_NEAR(m.offset_pitch_deg, 0.06061, 1e-4);
  EXPECT_NEAR(m.offset_roll_deg, -0.19836, 1e-4);
  EXPECT_EQ(m.dof, 25);
  ASSERT_TRUE(m.f_statistic.has_value());
  EXPECT_NEAR(*m.f_statistic, 7.583, 2e-3);
  // p for F = 7.583 with (1, 25): F(1, d) = t_d^2, two-sided t = 2.7538 with 25 dof gives
  // p ~ 0.0108; bracketed by the tabulated F_0.95(1,25) = 4.24 and F_0.99(1,25) = 7.77.
  EXPECT_GT(*m.yaw_p_value, 0.01);
  EXPECT_LT(*m.yaw_p_value, 0.05);
  EXPECT_NEAR(*m.yaw_p_value, 0.0108, 1e-3);
  EXPECT_TRUE(m.yaw_significant);
  EXPECT_EQ(rep->recommended, CalibrationModelKind::mounting);
  EXPECT_NE(rep->recommendation.find("MOUNTING"), std::string::npos);
  // The mounting model removes the roll-correlated part of the pitch differences.
  double rss_add = 0, rss_mnt = 0;
  for (const auto& r : rep->residuals) {
    rss_add += r.additive_pitch_deg * r.additive_pitch_deg;
    rss_mnt += r.mounting_pitch_deg * r.mounting_pitch_deg;
  }
  EXPECT_LT(rss_mnt, 0.7 * rss_add);
}

}  // namespace
}  // namespace plumb::model
