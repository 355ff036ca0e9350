// SPDX-License-Identifier: Apache-2.0
// Issue 13: plumbctl status's Nagios-style exit code from hand-made status replies
// (status_exit.hpp), including the optional `alarms` object of issue 14.
#include "status_exit.hpp"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

namespace {

using json = nlohmann::ordered_json;
using plumbctl::status_verdict;

json reply(int ok, int degraded, int faulted, const char* storage = "healthy") {
  return {{"health",
           {{"sensors", ok + degraded + faulted},
            {"ok", ok},
            {"degraded", degraded},
            {"faulted", faulted},
            {"storage_state", storage},
            {"storage_error", storage == std::string("faulted") ? "disk full" : ""},
            {"scheduler_alive", true},
            {"writer_alive", true}}}};
}

TEST(StatusExit, OkDegradedFaulted) {
  EXPECT_EQ(status_verdict(reply(4, 0, 0)).exit_code, 0);
  EXPECT_TRUE(status_verdict(reply(4, 0, 0)).reasons.empty());
  const auto d = status_verdict(reply(3, 1, 0));
  EXPECT_EQ(d.exit_code, 1);
  ASSERT_EQ(d.reasons.size(), 1u);
  EXPECT_EQ(d.reasons[0], "1 sensor degraded");
  EXPECT_EQ(status_verdict(reply(2, 1, 1)).exit_code, 2);
  EXPECT_EQ(status_verdict(reply(0, 0, 4)).reasons[0], "4 sensors faulted");
}

TEST(StatusExit, StorageFaultAndStalledThreadsAreCritical) {
  const auto s = status_verdict(reply(4, 0, 0, "faulted"));
  EXPECT_EQ(s.exit_code, 2);
  EXPECT_EQ(s.reasons[0], "storage faulted: disk full");
  EXPECT_EQ(status_verdict(reply(4, 0, 0, "starting")).exit_code, 0);
  json stalled = reply(4, 0, 0);
  stalled["health"]["writer_alive"] = false;
  EXPECT_EQ(status_verdict(stalled).exit_code, 2);
}

TEST(StatusExit, AlarmsObjectRaisesTheCode) {
  json r = reply(4, 0, 0);
  r["alarms"] = {{"alarm", 0}, {"warn", 0}};
  EXPECT_EQ(status_verdict(r).exit_code, 0);
  r["alarms"] = {{"alarm", 0}, {"warn", 2}};
  EXPECT_EQ(status_verdict(r).exit_code, 1);
  EXPECT_EQ(status_verdict(r).reasons.back(), "2 warnings");
  r["alarms"] = {{"alarm", 1}, {"warn", 2}};
  EXPECT_EQ(status_verdict(r).exit_code, 2);
  // A warn never lowers what the sensors say.
  json f = reply(3, 0, 1);
  f["alarms"] = {{"alarm", 0}, {"warn", 1}};
  EXPECT_EQ(status_verdict(f).exit_code, 2);
  // Malformed or absent fields count as nothing.
  EXPECT_EQ(status_verdict(json::object()).exit_code, 0);
  json odd = reply(4, 0, 0);
  odd["alarms"] = "none";
  EXPECT_EQ(status_verdict(odd).exit_code, 0);
}

}  // namespace
