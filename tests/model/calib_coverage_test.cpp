// SPDX-License-Identifier: Apache-2.0
// Coverage of the stated standard errors (issue 11): over 1000 seeded simulated field
// calibrations (14 positions, tilts up to +-2 deg in both axes, total station 2" and
// 2 mm + 2 ppm on faces I and II at 10 m with 1 m prism spacing, sensor noise 0.003 deg per
// reading at 1 Hz for 60 s), through the whole field-session path (grouping, three-prism
// attitude and first-order sigma, settled window) and the estimator, the truth must lie
// within +-1 SE in 68 +- 5 % and within +-2 SE in 95 +- 3 % of the calibrations, for the yaw
// and for both offsets. PLUMB_COVERAGE_RUNS=N changes the number of calibrations (to measure).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>

#include "field_sim.hpp"
#include "plumb/model/calibration.hpp"
#include "plumb/model/field_session.hpp"

namespace plumb::model {
namespace {

struct Coverage {
  int in1 = 0, in2 = 0, n = 0;
  double ss_err = 0, ss_se = 0;
  void add(double err, double se) {
    ++n;
    ss_err += err * err;
    ss_se += se * se;
    in1 += std::fabs(err) <= se;
    in2 += std::fabs(err) <= 2 * se;
  }
  double p1() const { return static_cast<double>(in1) / n; }
  double p2() const { return static_cast<double>(in2) / n; }
};

TEST(CalibCoverage, StandardErrorsCoverTheTruth) {
  const int kRuns =
      std::getenv("PLUMB_COVERAGE_RUNS") ? std::atoi(std::getenv("PLUMB_COVERAGE_RUNS")) : 1000;
  Coverage yaw, ox, oy;
  std::size_t outliers = 0;
  std::mt19937_64 rng(20261218);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  FieldSessionOptions fo;
  fo.sensor_noise_deg = 0.01;  // noise class (gate); the simulated noise is 0.003
  for (int run = 0; run < kRuns; ++run) {
    testsim::Truth tr;
    tr.yaw_deg = 2.0 * u(rng);
    tr.offset_x_deg = 0.3 * u(rng);
    tr.offset_y_deg = 0.3 * u(rng);
    testsim::SimOptions so;
    so.sensor_noise_deg = 0.003;
    const testsim::SimSession s = testsim::simulate(tr, so, rng);
    auto t = compute_field_session(s.file, s.marks, s.readings, fo);
    ASSERT_TRUE(t.has_value()) << t.error().message;
    const auto sessions = to_calibration_sessions(*t);
    ASSERT_EQ(sessions.size(), 14u);
    auto rep = estimate_calibration(sessions);
    ASSERT_TRUE(rep.has_value()) << rep.error().message;
    const MountingFit& m = rep->mounting;
    outliers += m.outliers.size();
    ASSERT_TRUE(m.yaw_estimable) << m.yaw_not_estimable_reason;
    yaw.add(*m.yaw_deg - tr.yaw_deg, *m.yaw_se_deg);
    ox.add(m.offset_x_deg - tr.offset_x_deg, m.offset_pitch_se_deg);
    oy.add(m.offset_y_deg - tr.offset_y_deg, m.offset_roll_se_deg);
  }
  std::printf("sessions screened out as outliers: %zu of %d\n", outliers, 14 * kRuns);
  for (const auto* c : {&yaw, &ox, &oy}) {
    const char* name = c == &yaw ? "yaw" : c == &ox ? "offset_x" : "offset_y";
    EXPECT_NEAR(c->p1(), 0.68, 0.05) << name;
    EXPECT_NEAR(c->p2(), 0.95, 0.03) << name;
    std::printf("%s: within 1 SE %.3f, within 2 SE %.3f, RMS error / RMS SE %.3f (%d runs)\n", name,
                c->p1(), c->p2(), std::sqrt(c->ss_err / c->ss_se), c->n);
  }
}

}  // namespace
}  // namespace plumb::model
