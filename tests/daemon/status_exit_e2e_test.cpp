// SPDX-License-Identifier: Apache-2.0
// Issue 13: `plumbctl status` exits like a Nagios check (docs/protocol.md "plumbctl exit codes:
// status") against the real plumbd polling two plumbsim sensors: 0 while both are ok and
// storage is healthy, 2 while the storage writer cannot commit (another process holds the
// database's write lock, as a stalled disk would: health.storage_state "faulted"), and 0
// again once the lock is gone. Text and --json alike. The sensor cases: exit 1 in
// StatusDegraded (status_degraded_test.cpp), exit 2 in Technician.StatusExitCodesFollowTheSensors.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <chrono>
#include <nlohmann/json.hpp>
#include <string>

#include "daemon_fixture.hpp"
#include "tower_toml.hpp"
#include "wait.hpp"

namespace {

using json = nlohmann::json;
using plumb::testing::Daemon;
using namespace std::chrono_literals;

const std::string kTwoSensors = plumb::testing::one_bus_scenario_json(11, R"(
      {"id": "jy", "preset": "jingyan-tll90s", "address": 1,
       "tilt": {"x_deg": 0.05, "y_deg": -0.03}, "noise_deg": 0.001},
      {"id": "jy2", "preset": "jingyan-tll90s", "address": 2,
       "tilt": {"x_deg": 0.02, "y_deg": 0.01}, "noise_deg": 0.001})");

struct Status {
  plumb::testing::CliRun text, js;
  json j;
};

// plumbctl status and status --json on the fixture's socket.
Status status(const Daemon& d) {
  Status s;
  const std::string sock = " --socket '" + d.socket() + "'";
  s.text = plumb::testing::run_plumbctl("status" + sock, d.dir() / "ctl.out", d.dir() / "ctl.err");
  s.js = plumb::testing::run_plumbctl("status --json" + sock, d.dir() / "ctl.out",
                                      d.dir() / "ctl.err");
  s.j = json::parse(s.js.out, nullptr, false);
  return s;
}

std::string dump(const Status& s) {
  return "text exit " + std::to_string(s.text.exit_code) + ":\n" + s.text.out + s.text.err +
         "json exit " + std::to_string(s.js.exit_code) + ":\n" + s.js.out + s.js.err;
}

// Polls every 100 ms for at most `limit`.
template <class F>
bool eventually(F&& f, std::chrono::seconds limit = 40s) {
  return plumb::testing::eventually(f, limit, 100ms);
}

TEST(StatusExitE2e, HealthyIsZeroAStorageFaultIsTwoAndItsEndZeroAgain) {
  Daemon d("\n" + plumb::testing::sensor_toml("jy2", 2), {}, kTwoSensors);
  ASSERT_TRUE(d.ready()) << d.log();
  Status s;
  // Both sensors ok, samples committed: 0.
  ASSERT_TRUE(eventually([&] {
    s = status(d);
    return s.text.exit_code == 0 && s.js.exit_code == 0 && s.j.is_object() &&
           s.j["health"]["ok"] == 2 && s.j["health"]["samples_committed"].get<std::int64_t>() > 0;
  })) << dump(s)
      << d.log();
  EXPECT_NE(s.text.out.find("2 sensors: 2 ok, 0 degraded, 0 faulted"), std::string::npos)
      << s.text.out;
  EXPECT_EQ(s.j["health"]["storage_state"], "healthy");

  // Another connection holds the write lock: the writer's commits fail and storage faults.
  sqlite3* lock = nullptr;
  ASSERT_EQ(sqlite3_open((d.dir() / "state/plumb.db").c_str(), &lock), SQLITE_OK);
  sqlite3_busy_timeout(lock, 10'000);  // the writer may be inside a commit right now
  ASSERT_EQ(sqlite3_exec(lock, "BEGIN EXCLUSIVE", nullptr, nullptr, nullptr), SQLITE_OK)
      << sqlite3_errmsg(lock);
  const bool faulted = eventually([&] {
    s = status(d);
    return s.text.exit_code == 2 && s.js.exit_code == 2 && s.j.is_object() &&
           s.j["health"]["storage_state"] == "faulted";
  });
  // The sensors stay ok: the 2 is the storage's alone.
  const json health = s.j.is_object() ? s.j["health"] : json();
  ASSERT_EQ(sqlite3_exec(lock, "ROLLBACK", nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(lock);
  ASSERT_TRUE(faulted) << dump(s) << d.log();
  EXPECT_EQ(health["ok"], 2) << health.dump();
  EXPECT_EQ(health["degraded"], 0) << health.dump();
  EXPECT_EQ(health["faulted"], 0) << health.dump();
  EXPECT_NE(health["storage_error"].get<std::string>(), "") << health.dump();
  EXPECT_NE(s.text.out.find("storage faulted"), std::string::npos) << s.text.out;

  // The lock is gone: the writer commits again and status is back to 0.
  ASSERT_TRUE(eventually([&] {
    s = status(d);
    return s.text.exit_code == 0 && s.js.exit_code == 0 && s.j.is_object() &&
           s.j["health"]["storage_state"] == "healthy";
  })) << dump(s)
      << d.log();
}

}  // namespace
