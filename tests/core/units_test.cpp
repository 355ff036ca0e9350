// SPDX-License-Identifier: Apache-2.0
// Tests of unit conversions (gon, DDD.MMSS, wrapping).
#include "plumb/units.hpp"

#include <gtest/gtest.h>

namespace u = plumb::units;

TEST(Units, GonAndRadians) {
  EXPECT_DOUBLE_EQ(u::gon_to_deg(400.0), 360.0);
  EXPECT_DOUBLE_EQ(u::gon_to_deg(100.0), 90.0);
  EXPECT_NEAR(u::deg_to_rad(180.0), u::kPi, 1e-15);
  EXPECT_NEAR(u::arcsec_to_rad(206264.806247), 1.0, 1e-9);
}

TEST(Units, Sexagesimal) {
  EXPECT_NEAR(u::dms_to_deg(12.3045), 12.0 + 30.0 / 60 + 45.0 / 3600, 1e-10);
  EXPECT_NEAR(u::dms_to_deg(-0.0030), -30.0 / 3600.0, 1e-10);  // -0 deg 00' 30"
  EXPECT_NEAR(u::dms_to_deg(359.5959), 359.0 + 59.0 / 60 + 59.0 / 3600, 1e-10);
  EXPECT_NEAR(u::dms_to_deg(10.0000), 10.0, 1e-12);
  EXPECT_NEAR(u::dms_to_deg(0.303), 0.5 + 30.0 / 3600.0, 1e-10);  // 0 deg 30' 30"
  EXPECT_NEAR(u::dms_to_deg(45.59595), 45.0 + 59.0 / 60 + 59.5 / 3600, 1e-10);
}

TEST(Units, Wrapping) {
  EXPECT_DOUBLE_EQ(u::wrap_360_deg(-10.0), 350.0);
  EXPECT_DOUBLE_EQ(u::wrap_360_deg(720.0), 0.0);
  EXPECT_DOUBLE_EQ(u::wrap_180_deg(190.0), -170.0);
  EXPECT_DOUBLE_EQ(u::wrap_180_deg(180.0), 180.0);
}
