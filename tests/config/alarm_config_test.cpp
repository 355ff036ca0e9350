// SPDX-License-Identifier: Apache-2.0
// [[alarm]] and [alarms] (config/src/alarm_config.cpp, docs/alarms.md "Configuration"): the
// example's commented alarms parse once uncommented, and bad ones name file, line and key.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "config_fixture.hpp"
#include "plumb/config/config.hpp"

namespace {

using plumb::config::parse;
using plumb::config::test::errors_of;
using plumb::config::test::kBase;
namespace a = plumb::alarms;

// A second level with two sensors (for disagreement).
const std::string kTwoLevels = kBase + R"(
[[level]]
name = "L2"
height_m = 45.0
)" + plumb::testing::sensor_table_toml("s2", "b0", "L2", 2) +
                               plumb::testing::sensor_table_toml("s3", "b0", "L2", 3);

TEST(AlarmConfig, ExampleAlarmsParseWhenUncommented) {
  std::ifstream in(std::string(PLUMB_SOURCE_DIR) + "/config/plumbd.example.toml");
  std::stringstream all;
  all << in.rdbuf();
  std::string text = all.str();
  const auto at = text.find("# [alarms]");
  ASSERT_NE(at, std::string::npos);
  std::string tail = text.substr(at), out;
  std::istringstream lines(tail);
  for (std::string line; std::getline(lines, line);) {
    out += (line.rfind("# ", 0) == 0 ? line.substr(2) : line == "#" ? "" : line) + "\n";
  }
  auto c = parse(text.substr(0, at) + out, "example.toml");
  ASSERT_TRUE(c) << c.error().message();
  ASSERT_EQ(c->alarms.size(), 6u);
  const auto& p = c->alarms[0];
  EXPECT_EQ(p.id, "plumb-L3");
  EXPECT_EQ(p.kind, a::Kind::plumbness);
  EXPECT_EQ(p.preset, "tia-222-plumbness");
  EXPECT_DOUBLE_EQ(*p.alarm_limit, 0.0025);
  EXPECT_TRUE(p.from_level.empty());  // the base
  EXPECT_EQ(c->alarms[2].against, a::Against::reference);
  EXPECT_EQ(c->alarms[4].sensors, (std::vector<std::string>{"L3-rion", "L3-bewis"}));
  EXPECT_EQ(c->alarms[5].persistence_s, 0.0);  // silent: none by default
  EXPECT_EQ(c->alarms[1].persistence_s, 120.0);
  EXPECT_EQ(c->alarm_hook.command, "/usr/local/bin/plumb-alarm");
  EXPECT_EQ(c->alarm_hook.queue, 16);
  // The example as shipped (alarms commented out) has none.
  auto shipped = parse(text, "example.toml");
  ASSERT_TRUE(shipped) << shipped.error().message();
  EXPECT_TRUE(shipped->alarms.empty());
}

TEST(AlarmConfig, DisagreementDefaultsToTheLevelsTwoSensors) {
  auto c = parse(kTwoLevels + R"(
[[alarm]]
id = "L2-pair"
kind = "disagreement"
level = "L2"
alarm_limit = 0.05
[[alarm]]
id = "plumb"
kind = "plumbness"
level = "L2"
from_level = "L1"
alarm_limit = 0.001
window_s = 0
)",
                 "t.toml");
  ASSERT_TRUE(c) << c.error().message();
  EXPECT_EQ(c->alarms[0].sensors, (std::vector<std::string>{"s2", "s3"}));
  EXPECT_EQ(c->alarms[1].from_level, "L1");
  EXPECT_EQ(c->alarms[1].window_s, 0.0);
}

TEST(AlarmConfig, ErrorsNameFileLineAndKey) {
  struct Case {
    const char* table;
    const char* expect;
  };
  const Case cases[] = {
      {"id = \"x\"\nkind = \"lean\"\nalarm_limit = 1",
       "t.toml:26: key 'alarm[0].kind': expected one of plumbness, tilt"},
      {"id = \"x\"\nkind = \"tilt\"\nlevel = \"L9\"\nalarm_limit = 1",
       "t.toml:27: key 'alarm[0].level': no [[level]] named 'L9'"},
      {"id = \"x\"\nkind = \"tilt\"\nlevel = \"L1\"",
       "t.toml:24: key 'alarm[0].alarm_limit': missing"},
      {"id = \"x\"\nkind = \"tilt\"\nlevel = \"L1\"\nwarn_limit = 2\nalarm_limit = 1",
       "key 'alarm[0].warn_limit': 2 is not below alarm_limit 1"},
      {"id = \"x\"\nkind = \"tilt\"\nlevel = \"L1\"\nalarm_limit = 1\nhysteresis = 1.5",
       "key 'alarm[0].hysteresis': expected a number in [0.01, 1]"},
      {"id = \"x\"\nkind = \"tilt\"\nlevel = \"L1\"\nalarm_limit = 1\nsensors = [\"s1\", \"s2\"]",
       "key 'alarm[0].sensors': applies to kind disagreement only"},
      {"id = \"x\"\nkind = \"tilt\"\nlevel = \"L1\"\nalarm_limit = 1\nlimit = 2",
       "t.toml:29: key 'alarm[0].limit': unknown key"},
      {"id = \"x y\"\nkind = \"silent\"\nsensor = \"s1\"\nalarm_limit = 5",
       "key 'alarm[0].id': 'x y': expected"},
      {"id = \"x\"\nkind = \"silent\"\nsensor = \"nope\"\nalarm_limit = 5",
       "key 'alarm[0].sensor': no [[sensor]] with id 'nope'"},
      {"id = \"x\"\nkind = \"plumbness\"\nlevel = \"L1\"\npreset = \"tia\"",
       "key 'alarm[0].preset': expected one of tia-222-plumbness"},
      {"id = \"x\"\nkind = \"plumbness\"\nlevel = \"L1\"\npreset = "
       "\"eia-222-d-guyed\"\nalarm_limit = 0.01",
       "give either preset or alarm_limit"},
      {"id = \"x\"\nkind = \"disagreement\"\nlevel = \"L1\"\nalarm_limit = 0.1",
       "level 'L1' has 1 sensors"},
      {"id = \"x\"\nkind = \"rate\"\nlevel = \"L1\"\nalarm_limit = 0.1\nagainst = \"reference\"",
       "a rate is a change already"},
  };
  for (const auto& c : cases) {
    const std::string text = kBase + "\n[[alarm]]\n" + c.table + "\n";
    EXPECT_NE(errors_of(text).find(c.expect), std::string::npos) << c.table << "\n->\n"
                                                                 << errors_of(text);
  }
  const std::string dup =
      kBase +
      "\n[[alarm]]\nid = \"x\"\nkind = \"silent\"\nsensor = \"s1\"\nalarm_limit = 5\n"
      "[[alarm]]\nid = \"x\"\nkind = \"silent\"\nsensor = \"s1\"\nalarm_limit = 6\n";
  EXPECT_NE(errors_of(dup).find("duplicate alarm id 'x' (first at line 24)"), std::string::npos)
      << errors_of(dup);
  const std::string hook = kBase + "\n[alarms]\non_alarm = \"notify.sh\"\non_alarm_queue = 0\n";
  EXPECT_NE(errors_of(hook).find("key 'alarms.on_alarm': 'notify.sh': expected an absolute path"),
            std::string::npos)
      << errors_of(hook);
  EXPECT_NE(errors_of(hook).find("key 'alarms.on_alarm_queue'"), std::string::npos);
}

}  // namespace
