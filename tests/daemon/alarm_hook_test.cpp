// SPDX-License-Identifier: Apache-2.0
// The on_alarm hook's worker (daemon/src/alarm_hook.hpp, docs/alarms.md "Hook") with real
// programs: the environment, a non-zero exit, a timeout, a program that is not there, and
// the bounded queue that drops its oldest run; plus the alarms' protocol parameters.
#include "../../daemon/src/alarm_hook.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <fstream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "plumb/protocol/protocol.hpp"
#include "process_util.hpp"

namespace {

using plumb::daemon::AlarmHook;
using plumb::daemon::HookRun;
using plumb::testing::read_file;
using plumb::testing::TempDir;

struct Reports {
  std::mutex mu;
  std::vector<std::string> messages;
  void add(const std::string& id, const std::string& m) {
    std::lock_guard lk(mu);
    messages.push_back(id + ": " + m);
  }
  std::string all() {
    std::lock_guard lk(mu);
    std::string s;
    for (const auto& m : messages) s += m + "\n";
    return s;
  }
  std::size_t size() {
    std::lock_guard lk(mu);
    return messages.size();
  }
};

std::string script(const TempDir& dir, const std::string& name, const std::string& body) {
  const std::string path = dir / name;
  std::ofstream(path) << "#!/bin/sh\n" << body;
  ::chmod(path.c_str(), 0755);
  return path;
}

HookRun run_of(const std::string& id, const std::string& kind) {
  return {id, {{"PLUMB_ALARM_ID", id}, {"PLUMB_ALARM_KIND", kind}, {"PLUMB_ALARM_UNIT", "deg"}}};
}

TEST(AlarmHook, RunsWithEnvironmentAndReportsFailures) {
  TempDir dir;
  const std::string out = dir / "env.txt";
  plumb::alarms::HookSettings s;
  s.command = script(dir, "hook.sh",
                     "env | grep '^PLUMB_ALARM_' | sort >> '" + out +
                         "'\n"
                         "[ \"$PLUMB_ALARM_KIND\" = fail ] && exit 3\n"
                         "[ \"$PLUMB_ALARM_KIND\" = hang ] && exec sleep 30\n"
                         "exit 0\n");
  s.timeout_s = 0.3;
  s.queue = 8;
  Reports reports;
  AlarmHook hook(s, [&](const std::string& id, const std::string& m) { reports.add(id, m); });
  ::setenv("PLUMB_ALARM_STALE", "from the daemon's own environment", 1);
  hook.push(run_of("a1", "tilt"));
  hook.push(run_of("a2", "fail"));
  hook.push(run_of("a3", "hang"));
  ASSERT_TRUE(hook.idle_within(10'000));
  ::unsetenv("PLUMB_ALARM_STALE");
  const std::string env = read_file(out);
  EXPECT_NE(env.find("PLUMB_ALARM_ID=a1\nPLUMB_ALARM_KIND=tilt\nPLUMB_ALARM_UNIT=deg\n"),
            std::string::npos)
      << env;
  EXPECT_EQ(env.find("PLUMB_ALARM_STALE"), std::string::npos) << env;  // never passed on
  ASSERT_EQ(reports.size(), 2u) << reports.all();
  EXPECT_NE(reports.all().find("a2: on_alarm " + s.command + " for alarm a2 exited with status 3"),
            std::string::npos)
      << reports.all();
  EXPECT_NE(reports.all().find("a3: on_alarm " + s.command + " for alarm a3 timed out after 0.3 s"),
            std::string::npos)
      << reports.all();
}

TEST(AlarmHook, MissingProgramAndFullQueue) {
  TempDir dir;
  Reports reports;
  plumb::alarms::HookSettings missing;
  missing.command = dir / "not-there";
  {
    AlarmHook hook(missing,
                   [&](const std::string& id, const std::string& m) { reports.add(id, m); });
    hook.push(run_of("m", "tilt"));
    ASSERT_TRUE(hook.idle_within(10'000));
  }
  EXPECT_NE(reports.all().find("could not be started"), std::string::npos) << reports.all();

  // Queue of 1: while the first run hangs (until killed), the second waits and the third
  // pushes it out; the drop is reported at once.
  Reports q;
  plumb::alarms::HookSettings slow;
  const std::string started = dir / "started";
  slow.command =
      script(dir, "slow.sh", "echo $PLUMB_ALARM_ID >> '" + started + "'\nexec sleep 30\n");
  slow.timeout_s = 0.5;
  slow.queue = 1;
  AlarmHook hook(slow, [&](const std::string& id, const std::string& m) { q.add(id, m); });
  hook.push(run_of("r1", "tilt"));
  // Wait until r1 runs (it left the queue), then fill the queue past its bound.
  for (int i = 0; i < 200 && read_file(started).empty(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  hook.push(run_of("r2", "tilt"));
  hook.push(run_of("r3", "tilt"));
  EXPECT_NE(
      q.all().find(
          "r2: on_alarm queue full (1 runs waiting): the oldest run, for alarm r2, was dropped"),
      std::string::npos)
      << q.all();
  ASSERT_TRUE(hook.idle_within(10'000));
  EXPECT_EQ(read_file(started), "r1\nr3\n");
}

TEST(AlarmsProtocol, AckNeedsIdAndReasonAndChangeAccess) {
  namespace p = plumb::protocol;
  using nlohmann::json;
  auto parse = [](const json& params, const char* method) {
    return p::parse_request(json{{"method", method}, {"params", params}}.dump(), 0);
  };
  auto ok = parse({{"id", "tilt-L1"}, {"reason", "inspected"}}, "alarms.ack");
  ASSERT_TRUE(ok);
  EXPECT_EQ(ok->alarm_id, "tilt-L1");
  EXPECT_EQ(ok->reason, "inspected");
  for (const json& bad :
       {json{{"id", "x"}}, json{{"reason", "r"}}, json{{"id", 3}, {"reason", "r"}}}) {
    auto r = parse(bad, "alarms.ack");
    ASSERT_FALSE(r) << bad;
    EXPECT_EQ(r.error().code, p::ErrorCode::invalid_params);
  }
  EXPECT_TRUE(parse(json::object(), "alarms"));
  EXPECT_EQ(p::access_of(p::Method::alarms_ack), p::Access::change);
  EXPECT_EQ(p::access_of(p::Method::alarms), p::Access::read);
  EXPECT_STREQ(p::to_string(p::Method::alarms_ack), "alarms.ack");
}

}  // namespace
