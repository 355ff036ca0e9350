// SPDX-License-Identifier: Apache-2.0
// The tower's base segment choice, [tower] base (docs/conventions.md §5, "Base segment").
#include <gtest/gtest.h>

#include <string>

#include "config_fixture.hpp"
#include "plumb/config/config.hpp"

namespace {

using plumb::config::parse;
using plumb::config::TowerBase;
using plumb::config::test::errors_of;
using plumb::config::test::kBase;

// kBase's [tower] table ends with "height_m = 50" on line 5.
std::string with_base(const std::string& line) {
  std::string t = kBase;
  const std::string anchor = "height_m = 50\n";
  t.insert(t.find(anchor) + anchor.size(), line);
  return t;
}

TEST(ConfigTowerBase, DefaultIsFixed) {
  auto r = parse(kBase, "t.toml");
  ASSERT_TRUE(r) << r.error().message();
  EXPECT_EQ(r->tower.base, TowerBase::fixed);
}

TEST(ConfigTowerBase, FixedOrRotating) {
  auto f = parse(with_base("base = \"fixed\"\n"), "t.toml");
  ASSERT_TRUE(f) << f.error().message();
  EXPECT_EQ(f->tower.base, TowerBase::fixed);
  auto r = parse(with_base("base = \"rotating\"\n"), "t.toml");
  ASSERT_TRUE(r) << r.error().message();
  EXPECT_EQ(r->tower.base, TowerBase::rotating);
}

TEST(ConfigTowerBase, ErrorsNameFileLineAndKey) {
  EXPECT_EQ(errors_of(with_base("base = \"hinged\"\n")),
            "t.toml:6: key 'tower.base': expected one of fixed, rotating, got 'hinged'");
  EXPECT_EQ(errors_of(with_base("base = 1\n")),
            "t.toml:6: key 'tower.base': expected a string, got an integer");
}

}  // namespace
