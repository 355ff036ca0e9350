// SPDX-License-Identifier: Apache-2.0
// The optional per-sensor temperature coefficients (docs/conventions.md §6, "Temperature").
#include <gtest/gtest.h>
#include <stdlib.h>

#include <fstream>
#include <sstream>
#include <string>

#include "config_fixture.hpp"
#include "plumb/config/config.hpp"

namespace {

using plumb::config::parse;
using plumb::config::test::errors_of;
using plumb::config::test::kBase;

// kBase's sensor is a JingYan, which reports no temperature; a WitMotion does (0x40).
std::string witmotion() {
  std::string t = kBase;
  t.replace(t.find("jingyan-tll90s"), 14, "witmotion-wt901c-485");
  return t;
}

TEST(ConfigTemperature, AbsentMeansNoCompensation) {
  auto r = parse(witmotion(), "t.toml");
  ASSERT_TRUE(r) << r.error().message();
  EXPECT_FALSE(r->sensors[0].temperature.has_value());
}

TEST(ConfigTemperature, AllThreeKeys) {
  auto r = parse(witmotion() +
                     "temp_coeff_x_deg_per_c = 0.0012\ntemp_coeff_y_deg_per_c = "
                     "-0.0008\ntemp_ref_c = 21.5\n",
                 "t.toml");
  ASSERT_TRUE(r) << r.error().message();
  ASSERT_TRUE(r->sensors[0].temperature.has_value());
  EXPECT_DOUBLE_EQ(r->sensors[0].temperature->coeff_x_deg_per_c, 0.0012);
  EXPECT_DOUBLE_EQ(r->sensors[0].temperature->coeff_y_deg_per_c, -0.0008);
  EXPECT_DOUBLE_EQ(r->sensors[0].temperature->ref_c, 21.5);
  // A RION reports its temperature in the BCD reply (layout field t).
  std::string rion = kBase;
  rion.replace(rion.find("\"modbus-rtu\""), 12, "\"bcd\"");
  rion.replace(rion.find("jingyan-tll90s"), 14, "rion-sca126t");
  auto b = parse(rion + "temp_coeff_x_deg_per_c = 0\ntemp_coeff_y_deg_per_c = 0\ntemp_ref_c = 0\n",
                 "t.toml");
  ASSERT_TRUE(b) << b.error().message();
  EXPECT_TRUE(b->sensors[0].temperature.has_value());
}

TEST(ConfigTemperature, ErrorsNameFileLineAndKey) {
  EXPECT_EQ(errors_of(witmotion() + "temp_coeff_x_deg_per_c = 0.001\n"),
            "t.toml:23: key 'sensor[0].temp_coeff_y_deg_per_c': missing; temperature "
            "compensation needs temp_coeff_x_deg_per_c, temp_coeff_y_deg_per_c and temp_ref_c "
            "together");
  EXPECT_EQ(errors_of(witmotion() + "temp_ref_c = 20\n"),
            "t.toml:23: key 'sensor[0].temp_coeff_x_deg_per_c': missing; temperature "
            "compensation needs temp_coeff_x_deg_per_c, temp_coeff_y_deg_per_c and temp_ref_c "
            "together");
  EXPECT_EQ(errors_of(witmotion() + "temp_coeff_x_deg_per_c = 0.001\ntemp_coeff_y_deg_per_c = "
                                    "0.5\ntemp_ref_c = 20\n"),
            "t.toml:24: key 'sensor[0].temp_coeff_y_deg_per_c': expected a number in [-0.1, "
            "0.1], got 0.5");
  EXPECT_EQ(errors_of(witmotion() + "temp_coeff_x_deg_per_c = \"0.001\"\ntemp_coeff_y_deg_per_c "
                                    "= 0\ntemp_ref_c = 20\n"),
            "t.toml:23: key 'sensor[0].temp_coeff_x_deg_per_c': expected a number in [-0.1, "
            "0.1], got a string");
  EXPECT_EQ(errors_of(witmotion() + "temp_coeff_x_deg_per_c = 0\ntemp_coeff_y_deg_per_c = "
                                    "0\ntemp_ref_c = 150\n"),
            "t.toml:25: key 'sensor[0].temp_ref_c': expected a number in [-60, 100], got 150");
  // A driver without a temperature cannot be compensated.
  EXPECT_EQ(errors_of(kBase + "temp_coeff_x_deg_per_c = 0.001\ntemp_coeff_y_deg_per_c = "
                              "0\ntemp_ref_c = 20\n"),
            "t.toml:23: key 'sensor[0].temp_coeff_x_deg_per_c': driver 'jingyan-tll90s' reports "
            "no temperature, so its readings cannot be temperature compensated (a Modbus map "
            "needs temperature_register_offset, a BCD layout a t field)");
}

// The example documents the keys as comments; uncommented, they must load as documented.
TEST(ConfigTemperature, TheExampleFilesCommentedKeysAreValid) {
  std::ifstream in(std::string(PLUMB_SOURCE_DIR) + "/config/plumbd.example.toml");
  std::stringstream buf;
  buf << in.rdbuf();
  std::string text = buf.str();
  for (const char* key :
       {"\n# temp_coeff_x_deg_per_c =", "\n# temp_coeff_y_deg_per_c =", "\n# temp_ref_c ="}) {
    const auto at = text.find(key);
    ASSERT_NE(at, std::string::npos) << key;
    text.erase(at + 1, 2);
  }
  unsetenv("PLUMB_BUS_DIR");
  auto r = parse(text, "example");
  ASSERT_TRUE(r) << r.error().message();
  ASSERT_TRUE(r->sensors[0].temperature.has_value());
  EXPECT_EQ(r->sensors[0].driver.driver, "witmotion-wt901c-485");
  EXPECT_DOUBLE_EQ(r->sensors[0].temperature->coeff_x_deg_per_c, 0.0012);
  EXPECT_DOUBLE_EQ(r->sensors[0].temperature->coeff_y_deg_per_c, -0.0008);
  EXPECT_DOUBLE_EQ(r->sensors[0].temperature->ref_c, 20.0);
  for (std::size_t i = 1; i < r->sensors.size(); ++i) EXPECT_FALSE(r->sensors[i].temperature);
}

}  // namespace
