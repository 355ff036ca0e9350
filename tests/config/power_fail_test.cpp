// SPDX-License-Identifier: Apache-2.0
// [storage] power_fail_chip / power_fail_line / power_fail_edge (docs/storage.md §3): the
// values, their defaults, and every error with its file, line and key.
#include <gtest/gtest.h>

#include "config_fixture.hpp"

namespace plumb::config {
namespace {

using test::errors_of;
using test::kBase;

TEST(ConfigPowerFail, AbsentMeansNoInput) {
  auto r = parse(kBase, "t.toml");
  ASSERT_TRUE(r) << r.error().message();
  EXPECT_TRUE(r->storage.power_fail_chip.empty());
  // An empty chip (an unset environment variable with an empty default) is no input either.
  auto e = parse(kBase + "[storage]\npower_fail_chip = \"\"\n", "t.toml");
  ASSERT_TRUE(e) << e.error().message();
  EXPECT_TRUE(e->storage.power_fail_chip.empty());
}

TEST(ConfigPowerFail, ChipLineAndEdge) {
  auto r =
      parse(kBase + "[storage]\npower_fail_chip = \"gpiochip1\"\npower_fail_line = 17\n", "t.toml");
  ASSERT_TRUE(r) << r.error().message();
  EXPECT_EQ(r->storage.power_fail_chip, "gpiochip1");
  EXPECT_EQ(r->storage.power_fail_line, 17u);
  EXPECT_FALSE(r->storage.power_fail_rising);  // default: falling (an active-low PFO)
  EXPECT_EQ(r->storage.power_fail_key_line, 24);
  auto rising = parse(kBase +
                          "[storage]\npower_fail_chip = \"/dev/gpiochip0\"\n"
                          "power_fail_line = 0\npower_fail_edge = \"rising\"\n",
                      "t.toml");
  ASSERT_TRUE(rising) << rising.error().message();
  EXPECT_TRUE(rising->storage.power_fail_rising);
  EXPECT_EQ(rising->storage.power_fail_line, 0u);
}

TEST(ConfigPowerFail, ErrorsNameFileLineAndKey) {
  EXPECT_EQ(errors_of(kBase + "[storage]\npower_fail_chip = \"gpiochip0\"\n"),
            "t.toml:23: key 'storage.power_fail_line': missing; expected an integer in [0, 1023]");
  EXPECT_EQ(
      errors_of(kBase + "[storage]\npower_fail_chip = \"gpiochip0\"\npower_fail_line = 1024\n"),
      "t.toml:25: key 'storage.power_fail_line': expected an integer in [0, 1023], got 1024");
  EXPECT_EQ(errors_of(kBase + "[storage]\npower_fail_chip = \"gpiochip0\"\npower_fail_line = 3\n"
                              "power_fail_edge = \"low\"\n"),
            "t.toml:26: key 'storage.power_fail_edge': expected one of falling, rising, got 'low'");
  EXPECT_EQ(errors_of(kBase + "[storage]\npower_fail_line = 3\n"),
            "t.toml:24: key 'storage.power_fail_line': needs power_fail_chip");
  EXPECT_EQ(errors_of(kBase + "[storage]\n\npower_fail_edge = \"rising\"\n"),
            "t.toml:25: key 'storage.power_fail_edge': needs power_fail_chip");
  EXPECT_EQ(errors_of(kBase + "[storage]\npower_fail_chip = 0\n"),
            "t.toml:24: key 'storage.power_fail_chip': expected a string, got an integer");
}

}  // namespace
}  // namespace plumb::config
