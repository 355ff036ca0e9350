// SPDX-License-Identifier: Apache-2.0
// SIGHUP with a changed socket.path or storage.path: both are applied (the socket is bound
// anew, the database switched after a flush); a socket path that cannot be bound leaves
// the daemon on its old socket, with a log line saying so.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <limits>

#include "plumb/storage/reader.hpp"
#include "process_util.hpp"
#include "rig.hpp"
#include "socket_client.hpp"
#include "tower_toml.hpp"

namespace {

using namespace plumb::testing;  // the support library (tests/support)
using namespace std::chrono_literals;

std::string config_text(const TempDir& dir, const std::string& socket, const std::string& db) {
  return ab_config_toml("reload", dir / "bus", socket, db);
}

void write(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

std::size_t stored(const std::string& db) {
  auto reader = plumb::storage::Reader::open(db);
  EXPECT_TRUE(reader) << reader.error().message;
  if (!reader) return 0;
  std::size_t n = 0;
  for (const char* id : {"a", "b"}) {
    auto all = reader->samples(id, 0, std::numeric_limits<std::int64_t>::max());
    EXPECT_TRUE(all) << all.error().message;
    if (all) n += all->size();
  }
  return n;
}

class ReloadPaths : public ::testing::Test {
 protected:
  void SetUp() override {
    write(dir_ / "scenario.json", scenario_ab_json(3));
    sim_ = std::make_unique<SimProcess>(dir_, dir_ / "scenario.json");
    ASSERT_TRUE(sim_->ready()) << sim_->err();
  }
  void TearDown() override {
    if (sim_) {
      EXPECT_EQ(sim_->stop(), 0);
    }
  }
  std::string log() const { return read_file(dir_ / "d.err"); }

  TempDir dir_;
  std::unique_ptr<SimProcess> sim_;
};

TEST_F(ReloadPaths, NewSocketAndStoragePathsAreApplied) {
  const std::string sock1 = dir_ / "run1/plumbd.sock", db1 = dir_ / "state1/plumb.db";
  const std::string sock2 = dir_ / "run2/plumbd.sock", db2 = dir_ / "state2/plumb.db";
  write(dir_ / "plumbd.toml", config_text(dir_, sock1, db1));
  DaemonProcess daemon(dir_, dir_ / "plumbd.toml");
  const std::int64_t before = wait_committed(sock1, 10);
  ASSERT_GE(before, 10) << log();
  const auto status1 = request(sock1, "status");
  ASSERT_TRUE(status1);

  write(dir_ / "plumbd.toml", config_text(dir_, sock2, db2));
  daemon.signal(SIGHUP);
  // The new socket answers, from the new database's writer; the old socket file is gone.
  ASSERT_GE(wait_committed(sock2, 10), 10) << log();
  EXPECT_FALSE(std::filesystem::exists(sock1));
  EXPECT_FALSE(request(sock1, "status", {}, 2s).has_value());
  EXPECT_TRUE(wait_for_text(dir_ / "d.err", "socket: moved from " + sock1 + " to " + sock2, 10s))
      << log();
  EXPECT_NE(log().find("storage: moving from " + db1 + " to " + db2), std::string::npos) << log();
  // The new socket's server reports the daemon's start, not its own.
  const auto status2 = request(sock2, "status");
  ASSERT_TRUE(status2);
  EXPECT_EQ((*status2)["result"]["daemon"]["started_utc_ns"],
            (*status1)["result"]["daemon"]["started_utc_ns"]);
  EXPECT_EQ((*status2)["result"]["daemon"]["pid"], (*status1)["result"]["daemon"]["pid"]);

  ASSERT_EQ(daemon.stop(30s), 0) << log();
  // The old database kept what was acknowledged before the reload; the new one got the rest.
  EXPECT_GE(stored(db1), static_cast<std::size_t>(before));
  EXPECT_GE(stored(db2), 10u);
  auto reader = plumb::storage::Reader::open(db1);
  ASSERT_TRUE(reader);
  auto a1 = reader->samples("a", 0, std::numeric_limits<std::int64_t>::max());
  auto reader2 = plumb::storage::Reader::open(db2);
  ASSERT_TRUE(reader2);
  auto a2 = reader2->samples("a", 0, std::numeric_limits<std::int64_t>::max());
  ASSERT_TRUE(a1 && a2 && !a1->empty() && !a2->empty());
  EXPECT_LT(a1->back().sample.time.utc_ns, a2->front().sample.time.utc_ns);  // no overlap
}

TEST_F(ReloadPaths, ASocketPathThatCannotBeBoundKeepsTheOldSocket) {
  const std::string sock1 = dir_ / "run1/plumbd.sock", db1 = dir_ / "state1/plumb.db";
  // A regular file where the new socket's directory would have to be.
  write(dir_ / "blocker", "not a directory\n");
  const std::string bad = dir_ / "blocker/plumbd.sock";
  write(dir_ / "plumbd.toml", config_text(dir_, sock1, db1));
  DaemonProcess daemon(dir_, dir_ / "plumbd.toml");
  const std::int64_t before = wait_committed(sock1, 5);
  ASSERT_GE(before, 5) << log();

  write(dir_ / "plumbd.toml", config_text(dir_, bad, db1));
  daemon.signal(SIGHUP);
  ASSERT_TRUE(wait_for_text(dir_ / "d.err", "socket: cannot move to " + bad, 30s)) << log();
  EXPECT_NE(log().find("staying on " + sock1), std::string::npos) << log();
  // Still reachable where it was, and still storing.
  EXPECT_GE(wait_committed(sock1, static_cast<std::uint64_t>(before) + 5), before + 5) << log();
  ASSERT_EQ(daemon.stop(30s), 0) << log();
}

}  // namespace
