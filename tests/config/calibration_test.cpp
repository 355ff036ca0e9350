// SPDX-License-Identifier: Apache-2.0
// [calibration] and a sensor's calibration_noise_deg (docs/calibration.md §9): defaults,
// values, and the FILE:LINE: key errors of out-of-range, mistyped and unknown keys.
#include <gtest/gtest.h>

#include "config_fixture.hpp"

namespace plumb::config {
namespace {

using test::errors_of;
using test::kBase;

TEST(CalibrationConfig, DefaultsWithoutTheSection) {
  auto r = parse(kBase, "t.toml");
  ASSERT_TRUE(r) << r.error().message();
  EXPECT_DOUBLE_EQ(r->calibration.settled_window_s, 60.0);
  EXPECT_DOUBLE_EQ(r->calibration.sensor_noise_deg, 0.01);
  EXPECT_DOUBLE_EQ(r->calibration.max_sigma_deg, 0.01);
  EXPECT_FALSE(r->sensors[0].calibration_noise_deg.has_value());
}

TEST(CalibrationConfig, SectionAndSensorNoiseClass) {
  auto r = parse(kBase +
                     "calibration_noise_deg = 0.002\n[calibration]\nsettled_window_s = 20\n"
                     "sensor_noise_deg = 0.005\nmax_sigma_deg = 0.02\n",
                 "t.toml");
  ASSERT_TRUE(r) << r.error().message();
  EXPECT_DOUBLE_EQ(r->calibration.settled_window_s, 20.0);
  EXPECT_DOUBLE_EQ(r->calibration.sensor_noise_deg, 0.005);
  EXPECT_DOUBLE_EQ(r->calibration.max_sigma_deg, 0.02);
  ASSERT_TRUE(r->sensors[0].calibration_noise_deg.has_value());
  EXPECT_DOUBLE_EQ(*r->sensors[0].calibration_noise_deg, 0.002);
}

TEST(CalibrationConfig, ErrorsNameFileLineAndKey) {
  // What is appended to kBase starts at line 23: the header, then the key at line 24.
  EXPECT_EQ(errors_of(kBase + "[calibration]\nsettled_window_s = 0\n"),
            "t.toml:24: key 'calibration.settled_window_s': expected a number in [1, 3600], "
            "got 0");
  EXPECT_EQ(errors_of(kBase + "[calibration]\nsensor_noise_deg = \"low\"\n"),
            "t.toml:24: key 'calibration.sensor_noise_deg': expected a number in [1e-05, 1], "
            "got a string");
  EXPECT_EQ(errors_of(kBase + "[calibration]\nmax_sigma_deg = 2\n"),
            "t.toml:24: key 'calibration.max_sigma_deg': expected a number in [0.0001, 1], "
            "got 2");
  EXPECT_EQ(errors_of(kBase + "[calibration]\nwindow_s = 30\n"),
            "t.toml:24: key 'calibration.window_s': unknown key");
  EXPECT_EQ(errors_of(kBase + "calibration_noise_deg = -0.1\n"),
            "t.toml:23: key 'sensor[0].calibration_noise_deg': expected a number in [1e-05, "
            "1], got -0.1");
}

}  // namespace
}  // namespace plumb::config
