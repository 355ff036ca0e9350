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
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <nlohmann/json.hpp>

#include "plumb/storage/reader.hpp"
#include "plumb/time.hpp"
#include "process_util.hpp"
#include "rig.hpp"
#include "socket_client.hpp"
#include "tower_toml.hpp"

namespace {

using namespace plumb::testing;  // the support library (tests/support)
using namespace std::chrono_literals;

const char* const kIds[] = {"s01", "s02", "s11", "s12"};

std::string config_text(const TempDir& dir) {
  return tower_toml("storm") +
         two_bus_sensors_toml(dir / "bus", 2, 1000, "byte_timeout_ms = 20\n") +
         storage_socket_toml(dir / "state/plumb.db", dir / "plumbd.sock");
}

std::uint64_t readings_of(const std::string& sock, const std::string& id) {
  auto r = request(sock, "sensors");
  if (!r || !r->value("ok", false)) return 0;
  for (const auto& s : (*r)["result"]["sensors"])
    if (s["id"] == id) return s["readings"].get<std::uint64_t>();
  return 0;
}

TEST(ReloadStorm, SighupStormKeepsEachSensorsIntervalAndCounters) {
  TempDir dir;
  write_rig_files(dir, two_bus_scenario_json(17, 2), config_text(dir));
  SimProcess sim(dir, dir / "scenario.json", 20s, "bus1");
  ASSERT_TRUE(sim.ready()) << sim.err();
  DaemonProcess daemon(dir, dir / "plumbd.toml");
  const std::string sock = dir / "plumbd.sock";

  // Running: every sensor has answered a few times.
  const auto until = std::chrono::steady_clock::now() + 60s;
  while (std::chrono::steady_clock::now() < until &&
         std::any_of(std::begin(kIds), std::end(kIds),
                     [&](const char* id) { return readings_of(sock, id) < 3; })) {
    std::this_thread::sleep_for(100ms);
  }
  const std::uint64_t before = readings_of(sock, "s01");
  ASSERT_GE(before, 3u) << read_file(dir / "d.err");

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
  EXPECT_GE(after, before + 7) << read_file(dir / "d.err");
  ASSERT_EQ(daemon.stop(60s), 0) << read_file(dir / "d.err");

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
  EXPECT_EQ(sim.stop(), 0);
}

}  // namespace
