// SPDX-License-Identifier: Apache-2.0
// Issue 13: `plumbctl status` exits 1 while a sensor is degraded (docs/protocol.md "plumbctl
// status exit codes"), against the real plumbd polling plumbsim, not hand-made JSON. The
// second sensor "jy2" is polled every 3 s and stops answering for 5.5 s: at most two polls
// and their two idle-slot retries fail, 4 consecutive failures, so it is degraded
// (degraded_after 1) and never faulted (faulted_after 5, poller/include/plumb/poller/
// bus_poller.hpp), then recovers. The faulted case (exit 2) is
// Technician.StatusExitCodesFollowTheSensors.
#include <gtest/gtest.h>

#include <chrono>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>

#include "daemon_fixture.hpp"
#include "wait.hpp"

namespace {

using json = nlohmann::json;
using plumb::testing::Daemon;
using namespace std::chrono_literals;

const char* kScenario = R"({
  "seed": 11,
  "buses": [{
    "name": "bus0", "baud": 115200, "turnaround_ms": 2,
    "sensors": [
      {"id": "jy", "preset": "jingyan-tll90s", "address": 1,
       "tilt": {"x_deg": 0.05, "y_deg": -0.03}, "noise_deg": 0.001},
      {"id": "jy2", "preset": "jingyan-tll90s", "address": 2,
       "tilt": {"x_deg": 0.02, "y_deg": 0.01}, "noise_deg": 0.001,
       "faults": [{"kind": "no_reply", "start_s": 6, "duration_s": 5.5}]}
    ]
  }]
})";

// Appended to the fixture's configuration after its [socket] table.
const std::string kSecondSensor = "\n" + plumb::testing::sensor_toml("jy2", 2, 3000);

// plumbctl `args` on the fixture's socket.
plumb::testing::CliRun plumbctl(const Daemon& d, const std::string& args) {
  return plumb::testing::run_plumbctl(args + " --socket '" + d.socket() + "'", d.dir() / "ctl.out",
                                      d.dir() / "ctl.err");
}

// Polls every 50 ms for at most `limit`.
template <class F>
bool eventually(F&& f, std::chrono::seconds limit) {
  return plumb::testing::eventually(f, limit, 50ms);
}

TEST(StatusDegraded, ExitOneWhileASensorIsDegradedThenZero) {
  Daemon d(kSecondSensor, {}, kScenario);
  ASSERT_TRUE(d.ready()) << d.log();
  plumb::testing::CliRun text, js;
  json j;
  // Text and JSON in one round, both within the degraded span.
  ASSERT_TRUE(eventually(
      [&] {
        text = plumbctl(d, "status");
        js = plumbctl(d, "status --json");
        j = json::parse(js.out, nullptr, false);
        return text.exit_code == 1 && js.exit_code == 1 && j.is_object();
      },
      40s))
      << text.exit_code << " " << text.out << "\n"
      << js.out << "\n"
      << d.log();
  EXPECT_NE(text.out.find("1 degraded"), std::string::npos) << text.out;
  EXPECT_EQ(j["health"]["degraded"], 1) << j.dump();
  EXPECT_EQ(j["health"]["faulted"], 0) << j.dump();
  EXPECT_EQ(j["health"]["ok"], 1) << j.dump();
  // The outage ends: jy2 recovers and status exits 0 again, without ever being faulted.
  ASSERT_TRUE(eventually([&] { return plumbctl(d, "status").exit_code == 0; }, 30s)) << d.log();
  auto ev = plumb::testing::request(d.socket(), "events",
                                    {{"sensor", "jy2"}, {"kinds", {"sensor_state"}}});
  ASSERT_TRUE(ev && (*ev)["ok"].get<bool>()) << (ev ? ev->dump() : "no reply");
  std::string details;
  for (const auto& e : (*ev)["result"]["events"]) details += e["detail"].get<std::string>() + "\n";
  EXPECT_NE(details.find("-> degraded"), std::string::npos) << details;
  EXPECT_EQ(details.find("faulted"), std::string::npos) << details;
}

}  // namespace
