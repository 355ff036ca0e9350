// SPDX-License-Identifier: Apache-2.0
// Alarms end to end (docs/alarms.md): plumbsim's scripted lean with sway
// (sim/scenarios/alarms-lean-sway.json) and a faulty sensor of two
// (alarms-disagreement.json), the real plumbd and plumbctl. Scenario time is compressed:
// seconds where a tower takes weeks.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "process_util.hpp"
#include "rig.hpp"
#include "socket_client.hpp"
#include "tower_toml.hpp"
#include "wait.hpp"

namespace {

using namespace std::chrono_literals;
using nlohmann::json;
using namespace plumb::testing;  // the support library (tests/support)

// Polls every 50 ms for at most 40 s.
template <class F>
bool eventually(F done, std::chrono::seconds limit = 40s) {
  return plumb::testing::eventually(done, limit, 50ms);
}

// The hook: writes its PLUMB_ALARM_* environment to hook.<id>.<state>.env; for a
// disagreement it hangs (the timeout must kill it).
constexpr const char* kHook = R"(#!/bin/sh
env | grep '^PLUMB_ALARM_' | sort > "$(dirname "$0")/hook.$PLUMB_ALARM_ID.$PLUMB_ALARM_STATE.env"
[ "$PLUMB_ALARM_KIND" = disagreement ] && exec sleep 30
exit 0
)";

// plumbsim on a scenario of sim/scenarios, and plumbd with one level L1 (10 m of a 30 m
// tower), the scenario's sensors polled every 100 ms, and `alarms` appended.
class Rig {
 public:
  Rig(const std::string& scenario, const std::vector<std::pair<std::string, int>>& sensors,
      const std::string& alarms) {
    std::ofstream(dir_ / "hook.sh") << kHook;
    ::chmod((dir_ / "hook.sh").c_str(), 0755);
    std::string cfg = tower_toml("t") + modbus_bus_toml(dir_ / "bus/bus0");
    for (const auto& [id, address] : sensors) {
      cfg += sensor_toml(id, address, 100);
    }
    cfg += storage_socket_toml(dir_ / "state/plumb.db", socket(), "durability_window_s = 1\n") +
           "[alarms]\non_alarm = \"" + dir_ / "hook.sh" + "\"\non_alarm_timeout_s = 0.5\n" + alarms;
    std::filesystem::create_directories(dir_ / "state");
    std::ofstream(dir_ / "plumbd.toml") << cfg;
    sim_ = std::make_unique<SimProcess>(
        dir_, std::string(PLUMB_SOURCE_DIR) + "/sim/scenarios/" + scenario);
    if (sim_->ready()) {
      t0_ = std::chrono::steady_clock::now();  // scenario time 0, at most a poll late
      start();
    }
  }
  void start() {
    daemon_ = std::make_unique<DaemonProcess>(dir_, dir_ / "plumbd.toml");
    ready_ = wait_latest(socket(), 40s);
  }
  void kill_hard() { daemon_->kill_hard(); }
  [[nodiscard]] bool ready() const { return ready_; }
  // Seconds of scenario time (a lower bound: plumbsim started just before t0_).
  [[nodiscard]] double scenario_s() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
  }
  [[nodiscard]] std::string socket() const { return dir_ / "plumbd.sock"; }
  [[nodiscard]] std::string log() const { return read_file(dir_ / "d.err"); }
  [[nodiscard]] const TempDir& dir() const { return dir_; }

  json call(const std::string& method, const json& params = json::object()) const {
    auto r = request(socket(), method, params, 15s);
    return r ? *r : json{{"ok", false}};
  }
  json alarm(const std::string& id) const {
    auto r = call("alarms");
    for (const auto& a : r["result"]["alarms"]) {
      if (a.value("id", "") == id) return a;
    }
    return json::object();
  }
  // The stored events of an alarm kind about `id` (detail JSON), oldest first.
  std::vector<json> events(const std::string& kind, const std::string& id) const {
    std::vector<json> out;
    auto r = call("events", {{"kinds", {kind}}});
    for (const auto& e : r["result"]["events"]) {
      if (!e.value("stored", false)) continue;
      auto d = json::parse(e.value("detail", ""), nullptr, false);
      if (d.is_object() && d.value("id", "") == id) out.push_back(d);
    }
    return out;
  }
  // plumbctl `args` on the rig's socket.
  CliRun plumbctl(const std::string& args) const {
    return run_plumbctl(args + " --socket '" + socket() + "'", dir_ / "ctl.out", dir_ / "ctl.err");
  }

 private:
  TempDir dir_;
  std::unique_ptr<SimProcess> sim_;
  std::unique_ptr<DaemonProcess> daemon_;
  bool ready_ = false;
  std::chrono::steady_clock::time_point t0_{};
};

// Tilt alarm 0.08 deg on L1, smoothed over one sway period (1 s), raised after 1.5 s, cleared
// below 0.8 x 0.08 = 0.064 deg. The scenario: sway of 0.1 deg (peaks beyond the limit) about
// zero for 8 s, a lean to 0.12 deg (reaching 0.08 at 8.67 s), held to 14 s, back to
// 0.072 deg (under the limit, over the hysteresis) until 19 s, then to zero.
const std::string kTiltAlarm =
    alarm_toml("tilt-L1", "tilt", "L1", 0.08, 1.0, 1.5, "hysteresis = 0.8\n");

TEST(AlarmsE2E, LeanRaisesAfterPersistenceNotSwayClearsWithHysteresisSurvivesKill) {
  Rig rig("alarms-lean-sway.json", {{"jy", 1}}, kTiltAlarm);
  ASSERT_TRUE(rig.ready()) << rig.log();
  // Sway alone: the smoothed value stays far under the limit although single readings pass it.
  ASSERT_TRUE(eventually([&] { return rig.alarm("tilt-L1")["value"].is_number(); })) << rig.log();
  double sway_max = 0;
  int sway_values = 0;
  json a;
  ASSERT_TRUE(eventually([&] {
    const double t = rig.scenario_s();
    a = rig.alarm("tilt-L1");
    if (t < 7.5 && a["value"].is_number()) {
      sway_max = std::max(sway_max, a["value"].get<double>());
      ++sway_values;
    }
    return a.value("state", "") != "ok";
  })) << rig.log();
  const double raised_s = rig.scenario_s();
  EXPECT_GT(sway_values, 5);
  // A full period in the window averages the 0.1 deg sway to ~0; a poll or two late or missed
  // under load (ASan, a busy CI core) leaves up to ~0.04 deg. Either way it is far under the
  // 0.08 deg limit, and the alarm is not raised before the lean (below).
  EXPECT_LT(sway_max, 0.05) << "the smoothed sway, over " << sway_values << " looks";
  // The lean passes the limit at 8.67 s (its smoothed value later): raised after 1.5 s more.
  EXPECT_GT(raised_s, 8.67 + 1.5 - 0.3) << "raised at " << a.dump();
  EXPECT_EQ(a["state"], "alarm");
  EXPECT_EQ(a["unit"], "deg");
  EXPECT_DOUBLE_EQ(a["limit"].get<double>(), 0.08);
  // Raised once, stored (not only queued), with the detail of the contract.
  std::vector<json> raised;
  ASSERT_TRUE(
      eventually([&] { return !(raised = rig.events("alarm_raised", "tilt-L1")).empty(); }));
  EXPECT_EQ(raised[0]["state"], "alarm");
  EXPECT_EQ(raised[0]["previous_state"], "ok");
  EXPECT_EQ(raised[0]["kind"], "tilt");
  EXPECT_EQ(raised[0]["level"], "L1");
  EXPECT_GE(raised[0]["value"].get<double>(), 0.08);
  // plumbctl: status exits 2 with an unacknowledged alarm; alarms lists it.
  auto st = rig.plumbctl("status");
  EXPECT_EQ(st.exit_code, 2) << st.out << st.err;
  EXPECT_NE(st.out.find("1 active (1 alarm"), std::string::npos) << st.out;
  auto list = rig.plumbctl("alarms");
  EXPECT_EQ(list.exit_code, 0);
  EXPECT_NE(list.out.find("tilt-L1"), std::string::npos) << list.out;
  // The hook ran with the alarm in its environment.
  const std::string env_file = rig.dir() / "hook.tilt-L1.alarm.env";
  ASSERT_TRUE(eventually(
      [&] { return read_file(env_file).find("PLUMB_ALARM_UTC_NS=") != std::string::npos; }));
  const std::string env = read_file(env_file);
  for (const char* want :
       {"PLUMB_ALARM_ID=tilt-L1", "PLUMB_ALARM_KIND=tilt", "PLUMB_ALARM_STATE=alarm",
        "PLUMB_ALARM_PREVIOUS_STATE=ok", "PLUMB_ALARM_LIMIT=0.08", "PLUMB_ALARM_UNIT=deg",
        "PLUMB_ALARM_VALUE=0."}) {
    EXPECT_NE(env.find(want), std::string::npos) << want << " in\n" << env;
  }

  // SIGKILL and restart: the state comes back from storage, and it is not raised again.
  rig.kill_hard();
  rig.start();
  ASSERT_TRUE(rig.ready()) << rig.log();
  const double restarted_s = rig.scenario_s();
  EXPECT_EQ(rig.alarm("tilt-L1")["state"], "alarm");
  EXPECT_NE(rig.log().find("alarm tilt-L1: alarm since"), std::string::npos) << rig.log();

  // Under the limit but over the hysteresis (0.072 deg, 15-19 s): still raised.
  bool seen_in_band = false;
  std::vector<json> cleared;
  std::ostringstream looks;  // scenario time: value, for a failure's message
  ASSERT_TRUE(eventually([&] {
    const json now = rig.alarm("tilt-L1");
    if (now["value"].is_number()) {
      const double v = now["value"].get<double>();
      looks << " " << rig.scenario_s() << "s:" << v;
      if (v > 0.066 && v < 0.078) {
        seen_in_band = true;
        EXPECT_EQ(now["state"], "alarm") << v;
      }
    }
    return now.value("state", "") == "ok";
  })) << rig.log();
  EXPECT_TRUE(seen_in_band) << "restarted at " << restarted_s << " s; values" << looks.str();
  ASSERT_TRUE(
      eventually([&] { return !(cleared = rig.events("alarm_cleared", "tilt-L1")).empty(); }));
  ASSERT_EQ(cleared.size(), 1u);
  EXPECT_LT(cleared[0]["value"].get<double>(), 0.064) << "values" << looks.str();
  EXPECT_EQ(cleared[0]["state"], "ok");
  EXPECT_EQ(rig.events("alarm_raised", "tilt-L1").size(), 1u);  // across the restart
  EXPECT_EQ(rig.plumbctl("status").exit_code, 0);
}

// Sensor b reads 0.2 deg more than a (an offset fault). The level's mean (0.1 deg) is over
// the tilt alarm's 0.05 deg: only the disagreement is raised, the tilt alarm is held.
const std::string kDisagreement = alarm_toml("tilt-L1", "tilt", "L1", 0.05, 1.0, 1.0) +
                                  alarm_toml("L1-pair", "disagreement", "L1", 0.05, 1.0, 1.0);

TEST(AlarmsE2E, FaultySensorGivesDisagreementNoStructuralAlarmAckAndHookTimeout) {
  Rig rig("alarms-disagreement.json", {{"a", 1}, {"b", 2}}, kDisagreement);
  ASSERT_TRUE(rig.ready()) << rig.log();
  ASSERT_TRUE(eventually([&] { return rig.alarm("L1-pair").value("state", "") == "alarm"; }))
      << rig.log();
  const json pair = rig.alarm("L1-pair");
  EXPECT_NEAR(pair["value"].get<double>(), 0.2, 0.01);
  EXPECT_EQ(pair["sensors"], json({"a", "b"}));
  // The hook hangs for a disagreement: killed after 0.5 s, an alarm_hook_failed event.
  ASSERT_TRUE(eventually([&] {
    auto r = rig.call("events", {{"kinds", {"alarm_hook_failed"}}});
    return !r["result"]["events"].empty();
  })) << rig.log();
  auto failed = rig.call("events", {{"kinds", {"alarm_hook_failed"}}})["result"]["events"][0];
  EXPECT_NE(failed.value("detail", "").find("timed out"), std::string::npos) << failed.dump();
  EXPECT_NE(read_file(rig.dir() / "hook.L1-pair.alarm.env").find("PLUMB_ALARM_KIND=disagreement"),
            std::string::npos);
  // The tilt alarm: evaluated, over its limit, but held (no event).
  const json tilt = rig.alarm("tilt-L1");
  EXPECT_EQ(tilt["state"], "ok");
  EXPECT_TRUE(tilt["suspect"].get<bool>());
  EXPECT_GT(tilt["value"].get<double>(), 0.05);
  EXPECT_TRUE(rig.events("alarm_raised", "tilt-L1").empty());

  // status: exit 2 while the disagreement is an unacknowledged alarm; ack (root is admin).
  EXPECT_EQ(rig.plumbctl("status --json").exit_code, 2);
  auto bad = rig.plumbctl("alarms ack tilt-L1 --reason 'nothing to ack'");
  EXPECT_EQ(bad.exit_code, 2) << bad.err;
  EXPECT_NE(bad.err.find("not active"), std::string::npos) << bad.err;
  EXPECT_EQ(rig.plumbctl("alarms ack nope --reason x").exit_code, 2);
  auto ack = rig.plumbctl("alarms ack L1-pair --reason 'sensor b to be replaced'");
  ASSERT_EQ(ack.exit_code, 0) << ack.err;
  EXPECT_EQ(rig.alarm("L1-pair")["state"], "acknowledged");
  // Given to the writer on the loop, committed right after the reply.
  std::vector<json> acks;
  ASSERT_TRUE(
      eventually([&] { return !(acks = rig.events("alarm_acknowledged", "L1-pair")).empty(); }));
  ASSERT_EQ(acks.size(), 1u);
  EXPECT_EQ(acks[0]["reason"], "sensor b to be replaced");
  EXPECT_EQ(acks[0]["previous_state"], "alarm");
  auto listed = json::parse(rig.plumbctl("alarms --json").out, nullptr, false);
  ASSERT_TRUE(listed.is_object());
  EXPECT_EQ(listed["counts"]["acknowledged"], 1);
  EXPECT_EQ(listed["alarms"].size(), 2u);
  auto status = rig.call("status")["result"]["alarms"];
  EXPECT_EQ(
      status,
      json({{"configured", 2}, {"active", 1}, {"warn", 0}, {"alarm", 0}, {"acknowledged", 1}}));
  EXPECT_EQ(rig.plumbctl("status").exit_code, 0);
  // Without a reason the daemon refuses.
  auto no_reason = rig.call("alarms.ack", {{"id", "L1-pair"}});
  EXPECT_EQ(no_reason["error"]["code"], 4) << no_reason.dump();
}

}  // namespace
