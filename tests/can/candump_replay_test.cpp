// SPDX-License-Identifier: Apache-2.0
// candump -l captures replayed through a socketpair into the CAN buses, against goldens.
//
// PLUMB_UPDATE_GOLDENS=1 rewrites the .golden files; the commit must say why they changed.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <sstream>

#include "plumb/drivers/can_bus.hpp"
#include "plumb/drivers/can_candump.hpp"
#include "plumb/time.hpp"

namespace plumb::drivers {
namespace {

const std::string kDir = std::string(PLUMB_SOURCE_DIR) + "/tests/captures/can/";

std::string describe(const DriverResult<RawReading>& r, const std::string& id) {
  if (!r) return fmt::format("{},error,{},{}", id, to_string(r.error().code), r.error().message);
  return fmt::format("{},{:.6f},{:.6f},{:.6f},{:.6f},0x{:02X}", r->sensor_id, r->x_deg, r->y_deg,
                     r->x_spread_deg, r->y_spread_deg, r->quality);
}

void check_golden(const std::string& name, const std::string& got) {
  const std::string path = kDir + name + ".golden";
  if (std::getenv("PLUMB_UPDATE_GOLDENS") != nullptr) {
    std::ofstream(path) << got;
    GTEST_SKIP() << "rewrote " << path;
  }
  std::ifstream in(path);
  ASSERT_TRUE(in.good()) << path << " missing: run with PLUMB_UPDATE_GOLDENS=1";
  std::stringstream ss;
  ss << in.rdbuf();
  EXPECT_EQ(got, ss.str()) << "replay of " << name << " differs from its golden";
}

// Feeds the capture in groups, polling every sensor after each group; `cut` says whether a
// frame ends a group.
template <class Cut>
std::string replay(const std::string& name, CanBusOptions o,
                   const std::vector<SensorOptions>& sensors, Cut cut) {
  auto cap = candump::load(kDir + name);
  EXPECT_TRUE(cap.has_value()) << cap.error().message;
  auto pair = CanChannel::socket_pair();
  auto bus = make_can_bus(o, std::move(pair->first)).value();
  for (const auto& s : sensors) EXPECT_TRUE(bus->add_sensor(s).has_value());
  CanChannel& feed = pair->second;
  std::string out;
  std::vector<candump::LoggedFrame> group;
  const auto flush = [&] {
    EXPECT_TRUE(candump::replay(group, feed, false).has_value());
    group.clear();
    for (std::size_t i = 0; i < bus->sensor_count(); ++i)
      out += describe(bus->poll(i, mono_now() + Millis(30)), sensors[i].id) + "\n";
    while (true) {  // what the bus sent (SDO requests, NMT, SYNC) is not replayed
      auto f = feed.read(MonoTime{});
      if (!f || !*f) break;
    }
  };
  for (const auto& f : cap->frames) {
    group.push_back(f);
    if (cut(f)) flush();
  }
  return out;
}

TEST(CandumpReplay, Cia410Node5) {
  CanBusOptions o;
  o.protocol = "canopen";
  o.configure_tpdo = false;  // the capture holds no 0x1800 exchange
  SensorOptions s;
  s.id = "node5";
  s.driver = "cia410";
  s.address = 5;
  const auto got = replay("cia410_node5_sync.log", o, {s}, [](const candump::LoggedFrame& f) {
    return !f.frame.extended && f.frame.id == 0x185;
  });
  check_golden("cia410_node5_sync.log", got);
}

TEST(CandumpReplay, J1939SsiSsi2) {
  CanBusOptions o;
  o.protocol = "j1939";
  SensorOptions a, b;
  a.id = "ssi-80";
  a.driver = "j1939-ssi";
  a.address = 0x80;
  b.id = "ssi2-81";
  b.driver = "j1939-ssi2";
  b.address = 0x81;
  std::int64_t window_end = 0;
  std::size_t seen = 0;
  const auto got = replay("j1939_ssi_ssi2.log", o, {a, b}, [&](const candump::LoggedFrame& f) {
    // 100 ms output periods of log time: cut after the 30th frame of each (3 per 10 ms).
    if (window_end == 0) window_end = f.utc_ns + 100 * kNsPerMs;
    return ++seen % 30 == 0;
  });
  check_golden("j1939_ssi_ssi2.log", got);
}

}  // namespace
}  // namespace plumb::drivers
