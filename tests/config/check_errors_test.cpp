// SPDX-License-Identifier: Apache-2.0
// Issue 13, --check-config: every error in one run, each once, at the key that is wrong,
// "did you mean" for misspelt keys and words, the article of the type ("an integer"), and a
// warning (not an error) for a serial device that does not exist now.
#include <gtest/gtest.h>

#include <algorithm>
#include <string>

#include "config_fixture.hpp"

namespace {

using plumb::config::parse;
using plumb::config::test::base_with;
using plumb::config::test::errors_of;
using plumb::config::test::kBase;

std::size_t count_of(const std::string& text, const std::string& needle) {
  std::size_t n = 0;
  for (auto p = text.find(needle); p != std::string::npos; p = text.find(needle, p + 1)) ++n;
  return n;
}

TEST(ConfigCheck, ReportsSingleKeyAndCrossCheckErrorsInOneRun) {
  // A mistyped baud rate (a key error) and a sensor at an undefined level (a cross-check):
  // before issue 13 the cross-checks ran only when every key was right.
  std::string text = base_with("baud = 9600", "baud = \"9600\"");
  text.replace(text.find("level = \"L1\""), 12, "level = \"L7\"");
  auto r = parse(text, "t.toml");
  ASSERT_FALSE(r);
  const std::string e = r.error().message();
  EXPECT_NE(e.find("t.toml:15: key 'bus[0].baud': expected an integer in [1200, 4000000], got a "
                   "string"),
            std::string::npos)
      << e;
  EXPECT_NE(e.find("t.toml:20: key 'sensor[0].level': sensor 's1' is at level 'L7', which is "
                   "not defined"),
            std::string::npos)
      << e;
  ASSERT_EQ(r.error().items.size(), 2u) << e;
  EXPECT_EQ(r.error().items[0].key, "bus[0].baud");
  EXPECT_EQ(r.error().items[0].line, 15);
  EXPECT_EQ(r.error().items[0].file, "t.toml");
  EXPECT_EQ(r.error().items[0].text(), r.error().problems[0]);
}

TEST(ConfigCheck, MissingKeysDoNotCascadeIntoCrossCheckErrors) {
  // A sensor without a bus or level is one error each, not also "bus '' is not defined".
  const std::string text = base_with("bus = \"b0\"\n", "");
  const std::string e = errors_of(text);
  EXPECT_EQ(e, "t.toml:17: key 'sensor[0].bus': missing; expected a string") << e;
}

TEST(ConfigCheck, UnknownKeysSuggestTheNearestKnownOne) {
  EXPECT_EQ(errors_of(kBase + "poll_intervl_ms = 1000\n"),
            "t.toml:23: key 'sensor[0].poll_intervl_ms': unknown key; did you mean "
            "'poll_interval_ms'?");
  EXPECT_EQ(errors_of(kBase + "[sotrage]\npath = \"/tmp/x.db\"\n"),
            "t.toml:23: key 'sotrage': unknown key; did you mean 'storage'?");
  // Nothing near: no guess.
  EXPECT_EQ(errors_of(kBase + "colour = \"red\"\n"),
            "t.toml:23: key 'sensor[0].colour': unknown key");
  // A misspelt word of a fixed set too.
  const std::string text = base_with("\"modbus-rtu\"", "\"modbus-rt\"");
  EXPECT_EQ(errors_of(text),
            "t.toml:13: key 'bus[0].protocol': expected one of modbus-rtu, bcd, canopen, j1939, "
            "got 'modbus-rt'; did you mean 'modbus-rtu'?");
}

TEST(ConfigCheck, DriverRefusalsPointAtTheWrongKey) {
  // address = 300 is the address's error, at its line (was reported as 'options').
  const std::string text = base_with("address = 1", "address = 300");
  EXPECT_EQ(errors_of(text),
            "t.toml:22: key 'sensor[0].address': sensor s1: Modbus address 300 outside 1..247");
  // An option's error names the option, at its line.
  const std::string e = errors_of(kBase + "[sensor.options]\nword_order = \"XYZW\"\n");
  EXPECT_NE(e.find("t.toml:24: key 'sensor[0].options.word_order': option word_order"),
            std::string::npos)
      << e;
}

TEST(ConfigCheck, TypeNamesTakeTheirArticle) {
  const std::string e = errors_of(kBase + "poll_interval_ms = [1]\nrange_deg = true\n");
  EXPECT_NE(e.find("got an array"), std::string::npos) << e;
  EXPECT_NE(e.find("got a boolean"), std::string::npos) << e;
  const std::string text = base_with("id = \"t1\"", "id = 7");
  EXPECT_NE(errors_of(text).find("key 'tower.id': expected a string, got an integer"),
            std::string::npos)
      << errors_of(text);
  EXPECT_EQ(errors_of(text).find("got a integer"), std::string::npos);
}

TEST(ConfigCheck, EachErrorIsReportedOnceOnItsOwnLine) {
  // A bus that cannot serve its sensors' poll intervals is one problem (one line), also with
  // a second error in the file.
  auto r = parse(kBase + "poll_interval_ms = 20\ncolour = 1\n", "t.toml");
  ASSERT_FALSE(r);
  const std::string e = r.error().message();
  EXPECT_EQ(count_of(e, "cannot serve"), 1u) << e;
  EXPECT_EQ(count_of(e, "\n"), r.error().problems.size() - 1) << e;
  for (const auto& p : r.error().problems) {
    EXPECT_EQ(p.rfind("t.toml:", 0), 0u) << p;
    EXPECT_EQ(count_of(p, "t.toml:"), 1u) << p;
  }
}

TEST(ConfigCheck, MissingSerialDeviceIsAWarningNotAnError) {
  std::string text = base_with("/dev/ttyUSB0", "/nonexistent/ttyUSB9");
  auto r = parse(text, "t.toml");
  ASSERT_TRUE(r) << r.error().message();
  const auto w = plumb::config::device_warnings(*r);
  ASSERT_EQ(w.size(), 1u);
  EXPECT_EQ(w[0].rfind("t.toml:14: key 'bus[0].device': warning: serial device "
                       "/nonexistent/ttyUSB9 does not exist now",
                       0),
            0u)
      << w[0];
  text.replace(text.find("/nonexistent/ttyUSB9"), 20, "/dev/null");
  auto ok = parse(text, "t.toml");
  ASSERT_TRUE(ok);
  EXPECT_TRUE(plumb::config::device_warnings(*ok).empty());
}

}  // namespace
