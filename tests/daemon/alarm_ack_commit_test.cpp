// SPDX-License-Identifier: Apache-2.0
// Issue 14: `alarms.ack` answers once the writer has committed the acknowledgement
// (docs/alarms.md "State machine", docs/protocol.md `alarms.ack`), against the real plumbd
// polling plumbsim. An ok reply means the row and the event are in the database when it
// arrives; with the database's write lock held elsewhere (a stalled disk) the reply is
// storage_timeout, the alarm is acknowledged in memory, and the row lands once the lock goes.
// And an ok reply survives a SIGKILL of plumbd right after it: restarted, the alarm is still
// acknowledged, by the same peer with the same reason.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <chrono>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "alarm_queries.hpp"
#include "daemon_fixture.hpp"
#include "plumb/storage/reader.hpp"
#include "wait.hpp"

namespace {

using json = nlohmann::json;
using namespace plumb::testing;  // the support library (tests/support)
using namespace std::chrono_literals;

// jy leans hypot(0.05, -0.03) = 0.058 deg (the fixture's scenario): both alarms are raised
// once their 2 s window (longer than the tower snapshot's period, so it never runs empty)
// and their 1 s persistence have passed.
const std::string kAlarms = "\n" + alarm_toml("tilt-a", "tilt", "L1", 0.02, 2.0, 1.0) + "\n" +
                            alarm_toml("tilt-b", "tilt", "L1", 0.03, 2.0, 1.0);

// Polls every 100 ms for at most `limit`.
template <class F>
bool eventually(F&& f, std::chrono::seconds limit = 30s) {
  return plumb::testing::eventually(f, limit, 100ms);
}

std::string state_of(const Daemon& d, const std::string& id) {
  const auto a = listed_alarm(d.socket(), id);
  return a ? (*a)["state"].get<std::string>() : "";
}

// The stored row of alarm `id` (nullopt: none or the database cannot be read).
std::optional<plumb::storage::AlarmStateRow> stored_row(const Daemon& d, const std::string& id) {
  auto rd = plumb::storage::Reader::open(d.dir() / "state/plumb.db");
  if (!rd) return std::nullopt;
  auto rows = rd->alarm_states();
  if (!rows) return std::nullopt;
  for (const auto& r : *rows)
    if (r.id == id) return r;
  return std::nullopt;
}

// The stored alarm_acknowledged events about `id`.
int stored_acks(const Daemon& d, const std::string& id) {
  return stored_alarm_events(d.dir() / "state/plumb.db",
                             plumb::storage::EventKind::alarm_acknowledged, id);
}

TEST(AlarmAckCommit, OkReplyMeansStoredAndAStalledDiskGivesStorageTimeout) {
  Daemon d(kAlarms);
  ASSERT_TRUE(d.ready()) << d.log();
  ASSERT_TRUE(eventually([&] {
    return state_of(d, "tilt-a") == "alarm" && state_of(d, "tilt-b") == "alarm";
  })) << request(d.socket(), "alarms")->dump()
      << "\n"
      << d.log();

  // 1. The ok reply comes after the commit: the row and the event are there when it arrives.
  auto a = request(d.socket(), "alarms.ack", {{"id", "tilt-a"}, {"reason", "crew on site"}}, 30s);
  ASSERT_TRUE(a && (*a)["ok"].get<bool>()) << (a ? a->dump() : "no reply");
  EXPECT_EQ((*a)["result"]["state"], "acknowledged");
  const auto row = stored_row(d, "tilt-a");
  ASSERT_TRUE(row) << "no stored row at the reply";
  EXPECT_TRUE(row->acknowledged);
  EXPECT_EQ(row->reason, "crew on site");
  EXPECT_FALSE(row->acknowledged_by.empty());
  EXPECT_EQ(stored_acks(d, "tilt-a"), 1);

  // 2. Another connection holds the write lock: the writer's commits fail (busy) and it holds
  // its commands back, as with a stalled disk.
  sqlite3* lock = nullptr;
  ASSERT_EQ(sqlite3_open((d.dir() / "state/plumb.db").c_str(), &lock), SQLITE_OK);
  // The writer may be inside a commit right now: wait for it rather than fail (busy).
  sqlite3_busy_timeout(lock, 10'000);
  ASSERT_EQ(sqlite3_exec(lock, "BEGIN EXCLUSIVE", nullptr, nullptr, nullptr), SQLITE_OK)
      << sqlite3_errmsg(lock);
  ASSERT_TRUE(eventually([&] {
    auto s = request(d.socket(), "status");
    return s && s->value("ok", false) && (*s)["result"]["health"]["storage_state"] == "faulted";
  })) << d.log();
  const auto t0 = std::chrono::steady_clock::now();
  auto b = request(d.socket(), "alarms.ack", {{"id", "tilt-b"}, {"reason", "stalled disk"}}, 40s);
  const double waited_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(b) << "no reply";
  ASSERT_FALSE((*b)["ok"].get<bool>()) << b->dump();
  EXPECT_EQ((*b)["error"]["code"], 15) << b->dump();
  EXPECT_EQ((*b)["error"]["name"], "storage_timeout");
  EXPECT_NE((*b)["error"]["message"].get<std::string>().find("'tilt-b' is acknowledged"),
            std::string::npos)
      << b->dump();
  EXPECT_GE(waited_s, 9.0);  // the socket's storage wait, 10 s
  // In memory it is acknowledged (status and alarms say so); the database does not have it.
  EXPECT_EQ(state_of(d, "tilt-b"), "acknowledged");
  const auto before = stored_row(d, "tilt-b");
  EXPECT_TRUE(!before || !before->acknowledged);
  EXPECT_EQ(stored_acks(d, "tilt-b"), 0);

  ASSERT_EQ(sqlite3_exec(lock, "ROLLBACK", nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(lock);
  // The writer resumes and stores it, once.
  EXPECT_TRUE(eventually(
      [&] {
        const auto r = stored_row(d, "tilt-b");
        return r && r->acknowledged && r->reason == "stalled disk";
      },
      60s))
      << d.log();
  EXPECT_TRUE(eventually([&] { return stored_acks(d, "tilt-b") == 1; }));
  EXPECT_EQ(state_of(d, "tilt-b"), "acknowledged");
}

TEST(AlarmAckCommit, AnOkReplySurvivesASigkillRightAfterIt) {
  Daemon d(kAlarms);
  ASSERT_TRUE(d.ready()) << d.log();
  ASSERT_TRUE(eventually([&] { return state_of(d, "tilt-a") == "alarm"; }))
      << request(d.socket(), "alarms")->dump() << "\n"
      << d.log();
  auto a = request(d.socket(), "alarms.ack", {{"id", "tilt-a"}, {"reason", "kill test"}}, 30s);
  ASSERT_TRUE(a && (*a)["ok"].get<bool>()) << (a ? a->dump() : "no reply");
  // No orderly stop, no writer flush: only what was committed before the reply is there.
  ASSERT_TRUE(d.kill_and_restart()) << d.log();
  const auto listed = listed_alarm(d.socket(), "tilt-a");
  ASSERT_TRUE(listed) << request(d.socket(), "alarms")->dump();
  EXPECT_EQ((*listed)["state"], "acknowledged") << listed->dump();
  EXPECT_EQ((*listed)["reason"], "kill test") << listed->dump();
  EXPECT_EQ((*listed)["acknowledged_by"], (*a)["result"]["acknowledged_by"]) << listed->dump();
  EXPECT_EQ(stored_acks(d, "tilt-a"), 1);
}

}  // namespace
