// SPDX-License-Identifier: Apache-2.0
// Tests of the optional per-sensor bracket-to-tower offset keys (docs/conventions.md §6).
#include <gtest/gtest.h>
#include <stdlib.h>

#include <fstream>
#include <sstream>
#include <string>

#include "config_fixture.hpp"
#include "plumb/config/config.hpp"

namespace {

using plumb::config::parse;

// kBase's last table is the sensor, so appended lines are its keys (line 23 is the first).
using plumb::config::test::errors_of;
using plumb::config::test::kBase;

TEST(ConfigBracketOffset, AbsentMeansUnknown) {
  auto r = parse(kBase, "t.toml");
  ASSERT_TRUE(r) << r.error().message();
  EXPECT_FALSE(r->sensors[0].bracket.has_value());
}

TEST(ConfigBracketOffset, BothTiltsAndAnOptionalYawCorrection) {
  auto r = parse(kBase + "bracket_offset_x_deg = -0.02\nbracket_offset_y_deg = 0.015\n", "t.toml");
  ASSERT_TRUE(r) << r.error().message();
  ASSERT_TRUE(r->sensors[0].bracket.has_value());
  EXPECT_DOUBLE_EQ(r->sensors[0].bracket->x_deg, -0.02);
  EXPECT_DOUBLE_EQ(r->sensors[0].bracket->y_deg, 0.015);
  EXPECT_DOUBLE_EQ(r->sensors[0].bracket->yaw_correction_deg, 0.0);
  auto y = parse(kBase +
                     "bracket_offset_x_deg = 0\nbracket_offset_y_deg = 0\n"
                     "bracket_yaw_correction_deg = -1.5\n",
                 "t.toml");
  ASSERT_TRUE(y) << y.error().message();
  ASSERT_TRUE(y->sensors[0].bracket.has_value());  // a surveyed zero is known, not unknown
  EXPECT_DOUBLE_EQ(y->sensors[0].bracket->yaw_correction_deg, -1.5);
}

TEST(ConfigBracketOffset, ErrorsNameLineAndKey) {
  EXPECT_EQ(errors_of(kBase + "bracket_offset_x_deg = 0.1\n"),
            "t.toml:23: key 'sensor[0].bracket_offset_y_deg': missing; a surveyed bracket "
            "offset needs both bracket_offset_x_deg and bracket_offset_y_deg");
  EXPECT_EQ(errors_of(kBase + "bracket_yaw_correction_deg = 0.5\n"),
            "t.toml:23: key 'sensor[0].bracket_offset_x_deg': missing; a surveyed bracket "
            "offset needs both bracket_offset_x_deg and bracket_offset_y_deg");
  EXPECT_EQ(errors_of(kBase + "bracket_offset_x_deg = 0.1\nbracket_offset_y_deg = 12.0\n"),
            "t.toml:24: key 'sensor[0].bracket_offset_y_deg': expected a number in [-10, 10], "
            "got 12");
  EXPECT_EQ(errors_of(kBase + "bracket_offset_x_deg = \"0.1\"\nbracket_offset_y_deg = 0\n"),
            "t.toml:23: key 'sensor[0].bracket_offset_x_deg': expected a number in [-10, 10], "
            "got a string");
  EXPECT_EQ(errors_of(kBase + "bracket_offset_x_deg = 0\nbracket_offset_y_deg = 0\n"
                              "bracket_yaw_correction_deg = 90\n"),
            "t.toml:25: key 'sensor[0].bracket_yaw_correction_deg': expected a number in "
            "[-45, 45], got 90");
}

// The example documents the keys as comments; uncommented, they must load as documented.
TEST(ConfigBracketOffset, TheExampleFilesCommentedKeysAreValid) {
  std::ifstream in(std::string(PLUMB_SOURCE_DIR) + "/config/plumbd.example.toml");
  std::stringstream buf;
  buf << in.rdbuf();
  std::string text = buf.str();
  int uncommented = 0;
  for (const char* key : {"\n# bracket_offset_x_deg =", "\n# bracket_offset_y_deg =",
                          "\n# bracket_yaw_correction_deg ="}) {
    const auto at = text.find(key);
    ASSERT_NE(at, std::string::npos) << key;
    text.erase(at + 1, 2);
    ++uncommented;
  }
  ASSERT_EQ(uncommented, 3);
  unsetenv("PLUMB_BUS_DIR");
  auto r = parse(text, "example");
  ASSERT_TRUE(r) << r.error().message();
  ASSERT_TRUE(r->sensors[0].bracket.has_value());
  EXPECT_DOUBLE_EQ(r->sensors[0].bracket->x_deg, -0.02);
  EXPECT_DOUBLE_EQ(r->sensors[0].bracket->y_deg, 0.015);
  EXPECT_DOUBLE_EQ(r->sensors[0].bracket->yaw_correction_deg, 0.4);
  for (std::size_t i = 1; i < r->sensors.size(); ++i) EXPECT_FALSE(r->sensors[i].bracket);
}

}  // namespace
