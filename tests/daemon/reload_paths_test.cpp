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
#include "socket_client.hpp"

namespace {

using plumb::testing::Child;
using plumb::testing::TempDir;
using namespace std::chrono_literals;

const char* kScenario = R"({"seed": 3, "buses": [{"name": "bus0", "baud": 115200,
  "turnaround_ms": 2, "sensors": [
  {"id": "a", "preset": "jingyan-tll90s", "address": 1, "tilt": {"x_deg": 0.01, "y_deg": 0.02}},
  {"id": "b", "preset": "jingyan-tll90s", "address": 2, "tilt": {"x_deg": 0.03, "y_deg": 0.04}}]}]})";

std::string config_text(const TempDir& dir, const std::string& socket, const std::string& db) {
  return R"([tower]
id = "reload"
x_azimuth_deg = 0.0
height_m = 30.0
[[level]]
name = "L1"
height_m = 10.0
[[bus]]
name = "bus0"
protocol = "modbus-rtu"
device = ")" + dir / "bus/bus0" + R"("
baud = 115200
response_timeout_ms = 200
byte_timeout_ms = 50
turnaround_ms = 5
[[sensor]]
id = "a"
bus = "bus0"
level = "L1"
driver = "jingyan-tll90s"
address = 1
poll_interval_ms = 100
[[sensor]]
id = "b"
bus = "bus0"
level = "L1"
driver = "jingyan-tll90s"
address = 2
poll_interval_ms = 100
[storage]
path = ")" + db + R"("
batch_max_ms = 100
[socket]
path = ")" + socket + "\"\n";
}

void write(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

// Polls `status` on the socket until samples_committed reaches `at_least`; -1 on timeout.
std::int64_t wait_committed(const std::string& socket, std::uint64_t at_least) {
  const auto end = std::chrono::steady_clock::now() + 60s;
  while (std::chrono::steady_clock::now() < end) {
    if (auto r = plumb::testing::request(socket, "status", {}, 2s); r && r->value("ok", false)) {
      const auto c = (*r)["result"]["health"]["samples_committed"].get<std::uint64_t>();
      if (c >= at_least) return static_cast<std::int64_t>(c);
    }
    std::this_thread::sleep_for(50ms);
  }
  return -1;
}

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
    write(dir_ / "scenario.json", kScenario);
    std::filesystem::create_directories(dir_ / "bus");
    sim_ = std::make_unique<Child>(
        std::vector<std::string>{PLUMBSIM_PATH, "--scenario", dir_ / "scenario.json", "--link-dir",
                                 dir_ / "bus"},
        std::map<std::string, std::string>{}, dir_ / "sim.out", dir_ / "sim.err");
    ASSERT_TRUE(plumb::testing::wait_for_text(dir_ / "sim.out", "\"bus\":\"bus0\"", 20s))
        << plumb::testing::read_file(dir_ / "sim.err");
  }
  void TearDown() override {
    if (sim_) {
      sim_->signal(SIGTERM);
      EXPECT_EQ(sim_->wait(20s), 0);
    }
  }
  std::string log() const { return plumb::testing::read_file(dir_ / "d.err"); }

  TempDir dir_;
  std::unique_ptr<Child> sim_;
};

TEST_F(ReloadPaths, NewSocketAndStoragePathsAreApplied) {
  const std::string sock1 = dir_ / "run1/plumbd.sock", db1 = dir_ / "state1/plumb.db";
  const std::string sock2 = dir_ / "run2/plumbd.sock", db2 = dir_ / "state2/plumb.db";
  write(dir_ / "plumbd.toml", config_text(dir_, sock1, db1));
  Child daemon({PLUMBD_PATH, "--config", dir_ / "plumbd.toml"}, {}, dir_ / "d.out", dir_ / "d.err");
  const std::int64_t before = wait_committed(sock1, 10);
  ASSERT_GE(before, 10) << log();

  write(dir_ / "plumbd.toml", config_text(dir_, sock2, db2));
  daemon.signal(SIGHUP);
  // The new socket answers, from the new database's writer; the old socket file is gone.
  ASSERT_GE(wait_committed(sock2, 10), 10) << log();
  EXPECT_FALSE(std::filesystem::exists(sock1));
  EXPECT_FALSE(plumb::testing::request(sock1, "status", {}, 2s).has_value());
  EXPECT_TRUE(plumb::testing::wait_for_text(dir_ / "d.err", "socket: moved from " + sock1 +
                                                                " to " + sock2, 10s))
      << log();
  EXPECT_NE(log().find("storage: moving from " + db1 + " to " + db2), std::string::npos) << log();

  daemon.signal(SIGTERM);
  ASSERT_EQ(daemon.wait(30s), 0) << log();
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
  Child daemon({PLUMBD_PATH, "--config", dir_ / "plumbd.toml"}, {}, dir_ / "d.out", dir_ / "d.err");
  const std::int64_t before = wait_committed(sock1, 5);
  ASSERT_GE(before, 5) << log();

  write(dir_ / "plumbd.toml", config_text(dir_, bad, db1));
  daemon.signal(SIGHUP);
  ASSERT_TRUE(plumb::testing::wait_for_text(dir_ / "d.err", "socket: cannot move to " + bad, 30s))
      << log();
  EXPECT_NE(log().find("staying on " + sock1), std::string::npos) << log();
  // Still reachable where it was, and still storing.
  EXPECT_GE(wait_committed(sock1, static_cast<std::uint64_t>(before) + 5),
            before + 5) << log();
  daemon.signal(SIGTERM);
  ASSERT_EQ(daemon.wait(30s), 0) << log();
}

}  // namespace
