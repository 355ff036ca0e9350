// SPDX-License-Identifier: Apache-2.0
// plumbsim's scripted lean (sim/README.md "Scenario maths", tilt.lean): interpolation, the
// truth it adds to the tower tilt, and the scenario files of the alarms' tests.
#include <gtest/gtest.h>

#include <cmath>

#include "plumb/sim/scenario.hpp"
#include "plumb/sim/scenario_json.hpp"

namespace {

using namespace plumb::sim;

TEST(SimLean, LinearBetweenPointsHeldOutside) {
  const std::vector<LeanPoint> lean{{5, 0.0, 0.0}, {6, 0.12, -0.02}, {11, 0.12, 0.0}};
  EXPECT_DOUBLE_EQ(lean_at(lean, 0).x_deg, 0.0);
  EXPECT_NEAR(lean_at(lean, 5.5).x_deg, 0.06, 1e-12);
  EXPECT_NEAR(lean_at(lean, 5.5).y_deg, -0.01, 1e-12);
  EXPECT_NEAR(lean_at(lean, 8.5).y_deg, -0.01, 1e-12);
  EXPECT_DOUBLE_EQ(lean_at(lean, 100).x_deg, 0.12);
  EXPECT_DOUBLE_EQ(lean_at({}, 3).x_deg, 0.0);
}

TEST(SimLean, AddsToTheTowerTiltWithSway) {
  auto spec = parse_scenario(R"({"buses": [{"name": "bus0", "sensors": [
      {"id": "s", "preset": "jingyan-tll90s",
       "tilt": {"x_deg": 0.01, "sway_amplitude_deg": 0.1, "sway_period_s": 1.0,
                "lean": [{"t_s": 0, "x_deg": 0}, {"t_s": 10, "x_deg": 0.2}]}}]}]})");
  ASSERT_TRUE(spec) << spec.error().message;
  const auto& s = spec->buses[0].sensors[0];
  // t = 5 s: lean 0.1, sway sin(2 pi 5) = 0.
  EXPECT_NEAR(truth_at(s, 0, 5.0).xt_deg, 0.11, 1e-9);
  EXPECT_NEAR(truth_at(s, 0, 5.25).xt_deg, 0.01 + 0.105 + 0.1, 1e-9);  // a sway peak
  auto bad = parse_scenario(R"({"buses": [{"name": "bus0", "sensors": [
      {"id": "s", "preset": "jingyan-tll90s",
       "tilt": {"lean": [{"t_s": 3, "x_deg": 0}, {"t_s": 3, "x_deg": 0.2}]}}]}]})");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("tilt.lean[1].t_s must be later"), std::string::npos)
      << bad.error().message;
}

TEST(SimLean, AlarmScenariosLoad) {
  for (const char* f : {"alarms-lean-sway.json", "alarms-disagreement.json"}) {
    auto spec = load_scenario(std::string(PLUMB_SOURCE_DIR) + "/sim/scenarios/" + f);
    EXPECT_TRUE(spec) << f << ": " << spec.error().message;
  }
}

}  // namespace
