// SPDX-License-Identifier: Apache-2.0
// SIGTERM while plumbd writes heavily (six sensors polled every 25 ms, long batches) loses
// no sample: every sample acknowledged before the signal (health.samples_committed) and
// every one the socket showed (`latest`) is in the database afterwards, and the samples
// still queued at the signal are flushed by the orderly stop (accepted == stored).
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>
#include <utility>

#include "plumb/storage/reader.hpp"
#include "process_util.hpp"
#include "socket_client.hpp"

namespace {

using plumb::testing::Child;
using plumb::testing::TempDir;
using namespace std::chrono_literals;

constexpr int kSensorsPerBus = 3;

std::string scenario() {
  nlohmann::json buses = nlohmann::json::array();
  for (int b = 0; b < 2; ++b) {
    nlohmann::json sensors = nlohmann::json::array();
    for (int i = 1; i <= kSensorsPerBus; ++i) {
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
  return nlohmann::json{{"seed", 11}, {"buses", buses}}.dump();
}

std::string config_text(const TempDir& dir) {
  std::string t = R"([tower]
id = "flush"
x_azimuth_deg = 0.0
height_m = 30.0
[[level]]
name = "L1"
height_m = 10.0
)";
  for (int b = 0; b < 2; ++b) {
    t += "[[bus]]\nname = \"bus" + std::to_string(b) + "\"\nprotocol = \"modbus-rtu\"\n" +
         "device = \"" + dir / ("bus/bus" + std::to_string(b)) + "\"\n" +
         "baud = 115200\nresponse_timeout_ms = 100\nbyte_timeout_ms = 20\n"
         "inter_request_pause_ms = 1\nturnaround_ms = 2\n";
  }
  for (int b = 0; b < 2; ++b) {
    for (int i = 1; i <= kSensorsPerBus; ++i) {
      t += "[[sensor]]\nid = \"s" + std::to_string(b) + std::to_string(i) + "\"\nbus = \"bus" +
           std::to_string(b) + "\"\nlevel = \"L1\"\ndriver = \"jingyan-tll90s\"\naddress = " +
           std::to_string(i) + "\npoll_interval_ms = 25\n";
    }
  }
  // Long batches: at the signal, up to 3 s of samples are accepted but not yet committed.
  t += "[storage]\npath = \"" + dir / "state/plumb.db" +
       "\"\nbatch_max_samples = 100000\nbatch_max_ms = 3000\n";
  t += "[socket]\npath = \"" + dir / "plumbd.sock" + "\"\n";
  return t;
}

TEST(SigtermFlush, HeavyWritingLosesNoAcknowledgedOrQueuedSample) {
  TempDir dir;
  std::ofstream(dir / "scenario.json") << scenario();
  std::ofstream(dir / "plumbd.toml") << config_text(dir);
  std::system(("mkdir -p '" + dir / "state" + "' '" + dir / "bus" + "'").c_str());

  Child sim({PLUMBSIM_PATH, "--scenario", dir / "scenario.json", "--link-dir", dir / "bus"}, {},
            dir / "sim.out", dir / "sim.err");
  ASSERT_TRUE(plumb::testing::wait_for_text(dir / "sim.out", "\"bus\":\"bus1\"", 20s))
      << plumb::testing::read_file(dir / "sim.err");
  Child daemon({PLUMBD_PATH, "--config", dir / "plumbd.toml"}, {}, dir / "d.out", dir / "d.err");

  // Wait until at least two batches are acknowledged and more samples are queued behind them.
  const std::string sock = dir / "plumbd.sock";
  std::uint64_t committed = 0, accepted = 0;
  const auto end = std::chrono::steady_clock::now() + 120s;
  while (std::chrono::steady_clock::now() < end) {
    if (auto r = plumb::testing::request(sock, "status"); r && r->value("ok", false)) {
      committed = (*r)["result"]["health"]["samples_committed"].get<std::uint64_t>();
      accepted = (*r)["result"]["health"]["samples_accepted"].get<std::uint64_t>();
      if (committed >= 300 && accepted > committed) break;
    }
    std::this_thread::sleep_for(50ms);
  }
  ASSERT_GE(committed, 300u) << plumb::testing::read_file(dir / "d.err");
  EXPECT_GT(accepted, committed);  // samples are queued behind the acknowledged ones
  // What the socket showed last, right before the signal: it must be stored too.
  auto latest = plumb::testing::request(sock, "latest");
  ASSERT_TRUE(latest && latest->value("ok", false)) << plumb::testing::read_file(dir / "d.err");
  std::set<std::pair<std::string, std::int64_t>> shown;
  for (const auto& s : (*latest)["result"]["samples"]) {
    shown.emplace(s["sensor"].get<std::string>(), s["utc_ns"].get<std::int64_t>());
  }
  EXPECT_EQ(shown.size(), 2u * kSensorsPerBus);
  daemon.signal(SIGTERM);
  ASSERT_EQ(daemon.wait(60s), 0) << plumb::testing::read_file(dir / "d.err");
  const std::string log = plumb::testing::read_file(dir / "d.err");

  // The orderly stop's own account: everything accepted was committed, nothing left over.
  const auto at = log.find("stopped: ");
  ASSERT_NE(at, std::string::npos) << log;
  unsigned long long final_accepted = 0, final_committed = 0, final_buffered = 0;
  ASSERT_EQ(std::sscanf(log.c_str() + at, "stopped: %llu samples accepted, %llu committed, %llu buffered",
                        &final_accepted, &final_committed, &final_buffered),
            3)
      << log;
  EXPECT_EQ(final_committed, final_accepted);
  EXPECT_EQ(final_buffered, 0u);
  EXPECT_GE(final_accepted, accepted);

  // And the database's: every accepted sample is there, so every acknowledged one is.
  auto reader = plumb::storage::Reader::open(dir / "state/plumb.db");
  ASSERT_TRUE(reader) << reader.error().message;
  std::uint64_t stored = 0;
  std::set<std::pair<std::string, std::int64_t>> found;
  for (int b = 0; b < 2; ++b) {
    for (int i = 1; i <= kSensorsPerBus; ++i) {
      const std::string id = "s" + std::to_string(b) + std::to_string(i);
      auto all = reader->samples(id, 0, std::numeric_limits<std::int64_t>::max());
      ASSERT_TRUE(all) << all.error().message;
      stored += all->size();
      for (const auto& s : *all) {
        if (shown.count({id, s.sample.time.utc_ns}) != 0) found.emplace(id, s.sample.time.utc_ns);
      }
    }
  }
  EXPECT_GE(stored, committed);
  EXPECT_EQ(stored, final_accepted);
  EXPECT_EQ(found, shown);
  sim.signal(SIGTERM);
  EXPECT_EQ(sim.wait(20s), 0);
}

}  // namespace
