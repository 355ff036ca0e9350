// SPDX-License-Identifier: Apache-2.0
// SIGTERM while plumbd writes heavily (six sensors polled every 25 ms, long batches) loses
// no sample: every sample acknowledged before the signal (health.samples_committed) and
// every one the socket showed (`latest`) is in the database afterwards, and the samples
// still queued at the signal are flushed by the orderly stop (accepted == stored).
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>
#include <utility>

#include "plumb/storage/reader.hpp"
#include "process_util.hpp"
#include "rig.hpp"
#include "socket_client.hpp"
#include "tower_toml.hpp"

namespace {

using namespace plumb::testing;  // the support library (tests/support)
using namespace std::chrono_literals;

constexpr int kSensorsPerBus = 3;

std::string config_text(const TempDir& dir) {
  // Long batches: at the signal, up to 3 s of samples are accepted but not yet committed.
  return tower_toml("flush") +
         two_bus_sensors_toml(
             dir / "bus", kSensorsPerBus, 25,
             "byte_timeout_ms = 20\ninter_request_pause_ms = 1\nturnaround_ms = 2\n") +
         storage_socket_toml(dir / "state/plumb.db", dir / "plumbd.sock",
                             "batch_max_samples = 100000\nbatch_max_ms = 3000\n");
}

TEST(SigtermFlush, HeavyWritingLosesNoAcknowledgedOrQueuedSample) {
  TempDir dir;
  write_rig_files(dir, two_bus_scenario_json(11, kSensorsPerBus), config_text(dir));

  SimProcess sim(dir, dir / "scenario.json", 20s, "bus1");
  ASSERT_TRUE(sim.ready()) << sim.err();
  DaemonProcess daemon(dir, dir / "plumbd.toml");

  // Wait until at least two batches are acknowledged and more samples are queued behind them.
  const std::string sock = dir / "plumbd.sock";
  std::uint64_t committed = 0, accepted = 0;
  const auto end = std::chrono::steady_clock::now() + 120s;
  while (std::chrono::steady_clock::now() < end) {
    if (auto r = request(sock, "status"); r && r->value("ok", false)) {
      committed = (*r)["result"]["health"]["samples_committed"].get<std::uint64_t>();
      accepted = (*r)["result"]["health"]["samples_accepted"].get<std::uint64_t>();
      if (committed >= 300 && accepted > committed) break;
    }
    std::this_thread::sleep_for(50ms);
  }
  ASSERT_GE(committed, 300u) << read_file(dir / "d.err");
  EXPECT_GT(accepted, committed);  // samples are queued behind the acknowledged ones
  // What the socket showed last, right before the signal: it must be stored too.
  auto latest = request(sock, "latest");
  ASSERT_TRUE(latest && latest->value("ok", false)) << read_file(dir / "d.err");
  std::set<std::pair<std::string, std::int64_t>> shown;
  for (const auto& s : (*latest)["result"]["samples"]) {
    shown.emplace(s["sensor"].get<std::string>(), s["utc_ns"].get<std::int64_t>());
  }
  EXPECT_EQ(shown.size(), 2u * kSensorsPerBus);
  ASSERT_EQ(daemon.stop(60s), 0) << read_file(dir / "d.err");
  const std::string log = read_file(dir / "d.err");

  // The orderly stop's own account: everything accepted was committed, nothing left over.
  const auto at = log.find("stopped: ");
  ASSERT_NE(at, std::string::npos) << log;
  unsigned long long final_accepted = 0, final_committed = 0, final_buffered = 0;
  ASSERT_EQ(
      std::sscanf(log.c_str() + at, "stopped: %llu samples accepted, %llu committed, %llu buffered",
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
  EXPECT_EQ(sim.stop(), 0);
}

}  // namespace
