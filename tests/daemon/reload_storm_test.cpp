// SPDX-License-Identifier: Apache-2.0
// A storm of SIGHUPs (issue 17 items 8 and 9): 100 reloads at 50 ms must not override the poll
// interval, since each sensor keeps its schedule across a reload when its settings did not
// change and reloads arriving during a reload are coalesced; and a sensor's reading counter
// counts on across the reloads instead of starting again at each.
//
// Real processes (plumbd, plumbsim) and real time, since the signals, the reload and the
// serial buses are the point; the waits are on conditions with generous bounds, and the one
// timing bound (no two samples of a sensor closer than half the 1 s interval; before the fix
// they came 46 ms apart) leaves half an interval for scheduling noise.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <iostream>
#include <limits>
#include <nlohmann/json.hpp>

#include "plumb/storage/reader.hpp"
#include "plumb/time.hpp"
#include "process_util.hpp"
#include "socket_client.hpp"

namespace {

using plumb::testing::Child;
using plumb::testing::TempDir;
using namespace std::chrono_literals;

const char* const kIds[] = {"s01", "s02", "s11", "s12"};

std::string scenario() {
  nlohmann::json buses = nlohmann::json::array();
  for (int b = 0; b < 2; ++b) {
    nlohmann::json sensors = nlohmann::json::array();
    for (int i = 1; i <= 2; ++i) {
      sensors.push_back({{"id", "s" + std::to_string(b) + std::to_string(i)},
                         {"preset", "jingyan-tll90s"},
                         {"address", i},
                         {"tilt", {{"x_deg", 0.01 * i}, {"y_deg", -0.02 * i}}}});
    }
    buses.push_back({{"name", "bus" + std::to_string(b)},
                     {"baud", 115200},
                     {"turnaround_ms", 1},
                     {"sensors", sensors}});
  }
  return nlohmann::json{{"seed", 17}, {"buses", buses}}.dump();
}

std::string config_text(const TempDir& dir) {
  std::string t =
      "[tower]\nid = \"storm\"\nx_azimuth_deg = 0.0\nheight_m = 30.0\n"
      "[[level]]\nname = \"L1\"\nheight_m = 10.0\n";
  for (int b = 0; b < 2; ++b) {
    t += "[[bus]]\nname = \"bus" + std::to_string(b) + "\"\nprotocol = \"modbus-rtu\"\n" +
         "device = \"" + dir / ("bus/bus" + std::to_string(b)) + "\"\n" +
         "baud = 115200\nresponse_timeout_ms = 100\nbyte_timeout_ms = 20\n";
  }
  for (int b = 0; b < 2; ++b) {
    for (int i = 1; i <= 2; ++i) {
      t += "[[sensor]]\nid = \"s" + std::to_string(b) + std::to_string(i) + "\"\nbus = \"bus" +
           std::to_string(b) +
           "\"\nlevel = \"L1\"\ndriver = \"jingyan-tll90s\"\naddress = " + std::to_string(i) +
           "\npoll_interval_ms = 1000\n";
    }
  }
  t += "[storage]\npath = \"" + dir / "state/plumb.db" + "\"\n";
  t += "[socket]\npath = \"" + dir / "plumbd.sock" + "\"\n";
  return t;
}

std::uint64_t readings_of(const std::string& sock, const std::string& id) {
  auto r = plumb::testing::request(sock, "sensors");
  if (!r || !r->value("ok", false)) return 0;
  for (const auto& s : (*r)["result"]["sensors"])
    if (s["id"] == id) return s["readings"].get<std::uint64_t>();
  return 0;
}

TEST(ReloadStorm, SighupStormKeepsEachSensorsIntervalAndCounters) {
  TempDir dir;
  std::ofstream(dir / "scenario.json") << scenario();
  std::ofstream(dir / "plumbd.toml") << config_text(dir);
  std::system(("mkdir -p '" + dir / "state" + "' '" + dir / "bus" + "'").c_str());
  Child sim({PLUMBSIM_PATH, "--scenario", dir / "scenario.json", "--link-dir", dir / "bus"}, {},
            dir / "sim.out", dir / "sim.err");
  ASSERT_TRUE(plumb::testing::wait_for_text(dir / "sim.out", "\"bus\":\"bus1\"", 20s))
      << plumb::testing::read_file(dir / "sim.err");
  Child daemon({PLUMBD_PATH, "--config", dir / "plumbd.toml"}, {}, dir / "d.out", dir / "d.err");
  const std::string sock = dir / "plumbd.sock";

  // Running: every sensor has answered a few times.
  const auto until = std::chrono::steady_clock::now() + 60s;
  while (std::chrono::steady_clock::now() < until &&
         std::any_of(std::begin(kIds), std::end(kIds),
                     [&](const char* id) { return readings_of(sock, id) < 3; })) {
    std::this_thread::sleep_for(100ms);
  }
  const std::uint64_t before = readings_of(sock, "s01");
  ASSERT_GE(before, 3u) << plumb::testing::read_file(dir / "d.err");

  const std::int64_t storm_start_utc_ns = plumb::utc_ns();
  for (int k = 0; k < 100; ++k) {
    daemon.signal(SIGHUP);
    std::this_thread::sleep_for(50ms);  // paces the producer: a storm of 100 SIGHUPs over 5 s
  }
  // The daemon answers again once the last reload is done; then a few more polls.
  std::uint64_t after = 0;
  const auto until2 = std::chrono::steady_clock::now() + 60s;
  while (std::chrono::steady_clock::now() < until2 &&
         (after = readings_of(sock, "s01")) < before + 7)
    std::this_thread::sleep_for(100ms);
  // The counter counted on through the storm (before the fix it restarted at each reload).
  EXPECT_GE(after, before + 7) << plumb::testing::read_file(dir / "d.err");
  daemon.signal(SIGTERM);
  ASSERT_EQ(daemon.wait(60s), 0) << plumb::testing::read_file(dir / "d.err");

  auto reader = plumb::storage::Reader::open(dir / "state/plumb.db");
  ASSERT_TRUE(reader) << reader.error().message;
  for (const char* id : kIds) {
    auto all = reader->samples(id, storm_start_utc_ns - plumb::kNsPerS,
                               std::numeric_limits<std::int64_t>::max());
    ASSERT_TRUE(all) << all.error().message;
    ASSERT_GE(all->size(), 5u) << id;
    std::int64_t closest = std::numeric_limits<std::int64_t>::max();
    for (std::size_t k = 1; k < all->size(); ++k)
      closest = std::min(closest, (*all)[k].sample.time.utc_ns - (*all)[k - 1].sample.time.utc_ns);
    std::cout << "[ measure ] " << id << ": " << all->size()
              << " samples around the storm, closest " << static_cast<double>(closest) / 1e6
              << " ms apart (interval 1000 ms)\n";
    EXPECT_GE(closest, 500 * plumb::kNsPerMs) << id;
  }
  sim.signal(SIGTERM);
  EXPECT_EQ(sim.wait(20s), 0);
}

}  // namespace
