// SPDX-License-Identifier: Apache-2.0
// End to end over CAN: plumbsim plays a CiA 410 node and a J1939 SSI2 sensor on unix
// SEQPACKET segments, plumbd polls them as interface "unix:PATH", stores and serves the
// samples (plumbctl latest/sensors), and `plumbctl probe --can` reads the node directly.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>

#include "plumb/storage/reader.hpp"
#include "process_util.hpp"
#include "rig.hpp"
#include "tower_toml.hpp"

namespace {

using namespace plumb::testing;  // the support library (tests/support)
using namespace std::chrono_literals;

// True device values (no mounting, device axes = sensor axes): the CANopen node reports in
// 0.01 deg (its 0x6000 resolution), without noise; the J1939 sensor alternates +-0.004 deg
// around its value, which the bus's averaging over a poll removes to the SSI2 step.
constexpr double kCoX = 1.25, kCoY = -0.5;
constexpr double kJX = -0.75, kJY = 0.3;

const char* kScenario = R"({
  "seed": 11,
  "buses": [
    {"name": "can0", "protocol": "canopen", "sensors": [
      {"id": "co", "preset": "cia410", "address": 5,
       "tilt": {"x_deg": 1.25, "y_deg": -0.5}, "noise_deg": 0}]},
    {"name": "can1", "protocol": "j1939", "sensors": [
      {"id": "j", "preset": "j1939-ssi2", "address": 128,
       "tilt": {"x_deg": -0.75, "y_deg": 0.3}, "noise_deg": 0.004}]}
  ]
})";

std::string config_text(const TempDir& dir) {
  return tower_toml("can-e2e", {{"L1", 10.0}, {"L2", 20.0}}) + "[[bus]]\nname = \"can0\"\n" +
         "protocol = \"canopen\"\ninterface = \"unix:" + dir / "bus/can0" +
         "\"\nheartbeat_timeout_ms = 2000\n[[bus]]\nname = \"can1\"\nprotocol = \"j1939\"\n" +
         "interface = \"unix:" + dir / "bus/can1" + "\"\n" +
         sensor_toml("co", 5, 200, "L1", "cia410", "", "can0") +
         sensor_toml("j", 0x80, 200, "L2", "j1939-ssi2", "", "can1") +
         storage_socket_toml(dir / "state/plumb.db", dir / "plumbd.sock", "batch_max_ms = 100\n");
}

void write(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

// Runs plumbctl to completion (bounded) and returns its exit status; stdout in `out`.
int plumbctl(const TempDir& dir, std::vector<std::string> args, std::string& out) {
  args.insert(args.begin(), PLUMBCTL_PATH);
  Child c(args, {}, dir / "ctl.out", dir / "ctl.err");
  const int rc = c.wait(30s);
  out = read_file(dir / "ctl.out");
  return rc;
}

// `plumbctl sensors --json` until every sensor has at least `n` readings, or the timeout.
nlohmann::json wait_for_readings(const TempDir& dir, std::uint64_t n,
                                 std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  nlohmann::json last;
  while (std::chrono::steady_clock::now() < end) {
    std::string out;
    if (plumbctl(dir, {"sensors", "--json", "--socket", dir / "plumbd.sock"}, out) == 0) {
      last = nlohmann::json::parse(out, nullptr, false);
      bool all = last.is_object() && last.contains("sensors") && !last["sensors"].empty();
      if (all) {
        for (const auto& s : last["sensors"]) all = all && s.value("readings", 0ULL) >= n;
      }
      if (all) return last;
    }
    std::this_thread::sleep_for(100ms);
  }
  return last;
}

TEST(CanEndToEnd, PlumbdPollsSimulatedCanSensorsStoresAndServesThem) {
  TempDir dir;
  write(dir / "scenario.json", kScenario);
  write(dir / "plumbd.toml", config_text(dir));
  std::system(("mkdir -p '" + dir / "state" + "' '" + dir / "bus" + "'").c_str());

  SimProcess sim(dir, dir / "scenario.json", 10s, "can1");
  ASSERT_TRUE(sim.ready()) << sim.err();
  const std::string sim_out = read_file(dir / "sim.out");
  EXPECT_NE(sim_out.find("\"interface\":\"unix:" + dir / "bus/can0" + "\""), std::string::npos)
      << sim_out;
  EXPECT_NE(sim_out.find("\"protocol\":\"canopen\""), std::string::npos) << sim_out;

  DaemonProcess daemon(dir, dir / "plumbd.toml");
  ASSERT_TRUE(wait_for_text(dir / "d.err", "bus can1: j1939 on unix:", 20s))
      << read_file(dir / "d.err");

  // Served: both sensors ok with readings, and their latest samples carry the device values.
  const nlohmann::json sensors = wait_for_readings(dir, 8, 60s);
  ASSERT_TRUE(sensors.contains("sensors")) << sensors.dump() << read_file(dir / "d.err");
  for (const auto& s : sensors["sensors"]) {
    EXPECT_EQ(s.value("state", ""), "ok") << s.dump();
    EXPECT_GE(s.value("readings", 0ULL), 8u) << s.dump() << read_file(dir / "d.err");
  }
  std::string out;
  ASSERT_EQ(plumbctl(dir, {"latest", "--json", "--socket", dir / "plumbd.sock"}, out), 0) << out;
  const auto latest = nlohmann::json::parse(out, nullptr, false);
  ASSERT_TRUE(latest.contains("samples")) << out;
  int seen = 0;
  for (const auto& s : latest["samples"]) {
    const std::string id = s.value("sensor", "");
    const double x = s.value("x_deg", 1e9), y = s.value("y_deg", 1e9);
    if (id == "co") {
      EXPECT_NEAR(x, kCoX, 1e-9) << out;
      EXPECT_NEAR(y, kCoY, 1e-9) << out;
      ++seen;
    } else if (id == "j") {
      EXPECT_NEAR(x, kJX, 0.005) << out;
      EXPECT_NEAR(y, kJY, 0.005) << out;
      ++seen;
    }
  }
  EXPECT_EQ(seen, 2) << out;

  // A second client on the same segment: plumbctl probe reads the node while plumbd polls.
  ASSERT_EQ(plumbctl(dir,
                     {"probe", "--can", "unix:" + dir / "bus/can0", "--driver", "cia410", "--node",
                      "5", "--count", "3", "--interval-ms", "50", "--json"},
                     out),
            0)
      << out << read_file(dir / "ctl.err");
  int probe_lines = 0;
  for (std::size_t p = out.find("\"status\":\"ok\""); p != std::string::npos;
       p = out.find("\"status\":\"ok\"", p + 1))
    ++probe_lines;
  EXPECT_EQ(probe_lines, 3) << out;
  EXPECT_NE(out.find("\"x_deg\":1.25"), std::string::npos) << out;
  EXPECT_NE(out.find("\"y_deg\":-0.5"), std::string::npos) << out;

  ASSERT_EQ(daemon.stop(), 0) << read_file(dir / "d.err");

  // Stored.
  auto reader = plumb::storage::Reader::open(dir / "state/plumb.db");
  ASSERT_TRUE(reader) << reader.error().message;
  for (const char* id : {"co", "j"}) {
    SCOPED_TRACE(id);
    auto all = reader->samples(id, 0, std::numeric_limits<std::int64_t>::max());
    ASSERT_TRUE(all) << all.error().message;
    ASSERT_GE(all->size(), 8u);
    std::cout << "stored samples of " << id << ": " << all->size() << "\n";
    for (const auto& s : *all) {
      if (std::string(id) == "co") {
        EXPECT_NEAR(s.sample.x_deg, kCoX, 1e-9);
        EXPECT_NEAR(s.sample.y_deg, kCoY, 1e-9);
      } else {
        EXPECT_NEAR(s.sample.x_deg, kJX, 0.005);
        EXPECT_NEAR(s.sample.y_deg, kJY, 0.005);
      }
    }
  }
  EXPECT_EQ(sim.stop(), 0) << sim.err();
}

}  // namespace
