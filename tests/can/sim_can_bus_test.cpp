// SPDX-License-Identifier: Apache-2.0
// plumbsim's CAN segment (sim/sim_can_bus.hpp): validation, the truth it plays, one simulated
// segment per client, the socket file removed at the end.
#include "plumb/sim/sim_can_bus.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include "plumb/drivers/can_bus.hpp"
#include "plumb/time.hpp"
#include "process_util.hpp"

namespace plumb::sim {
namespace {

using namespace std::chrono_literals;

SensorSpec can_sensor(const std::string& id, const std::string& preset, int address, double x,
                      double y) {
  SensorSpec s;
  s.id = id;
  s.preset = preset;
  s.address = address;
  s.tilt.x_deg = x;
  s.tilt.y_deg = y;
  s.noise_deg = 0.0;
  return s;
}

TEST(SimCanBus, RejectsBadNodesAndMixedProtocols) {
  plumb::testing::TempDir dir;
  BusSpec b;
  b.name = "c";
  b.sensors = {can_sensor("a", "cia410", 0, 0, 0)};
  auto r = SimCanBus::create(b, 1, dir / "c");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("node id 0 not in 1..127"), std::string::npos)
      << r.error().message;
  b.sensors = {can_sensor("a", "cia410", 3, 0, 0), can_sensor("b", "j1939-ssi", 0x80, 0, 0)};
  r = SimCanBus::create(b, 1, dir / "c");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("sensor b (j1939-ssi) does not speak canopen"),
            std::string::npos)
      << r.error().message;
  b.sensors = {can_sensor("a", "witmotion-wt901c-485", 3, 0, 0)};
  EXPECT_FALSE(is_can_bus(b));
  b.protocol = "j1939";
  EXPECT_TRUE(is_can_bus(b));
}

TEST(SimCanBus, EveryClientGetsTheScenarioValues) {
  plumb::testing::TempDir dir;
  BusSpec b;
  b.name = "c";
  b.sensors = {can_sensor("n3", "cia410", 3, 2.5, -1.25),
               can_sensor("n9", "cia410", 9, -0.5, 0.75)};
  b.sensors[1].device_x = "-Y";  // the node's slope long field reports -Y
  b.sensors[1].device_y = "+X";
  auto sim = SimCanBus::create(b, 1, dir / "c");
  ASSERT_TRUE(sim) << sim.error().message;
  (*sim)->start();
  EXPECT_EQ((*sim)->interface(), "unix:" + dir / "c");
  for (int client = 0; client < 2; ++client) {
    SCOPED_TRACE(client);
    drivers::CanBusOptions o;
    o.protocol = "canopen";
    o.interface = (*sim)->interface();
    auto bus = drivers::make_can_bus(o);
    ASSERT_TRUE(bus) << bus.error().message;
    ASSERT_TRUE((*bus)->add_sensor({"n3", "cia410", 3, {}}));
    ASSERT_TRUE((*bus)->add_sensor({"n9", "cia410", 9, {}}));
    auto r3 = (*bus)->poll(0, mono_now() + 2s);
    ASSERT_TRUE(r3) << r3.error().message;
    EXPECT_NEAR(r3->x_deg, 2.5, 1e-9);
    EXPECT_NEAR(r3->y_deg, -1.25, 1e-9);
    auto r9 = (*bus)->poll(1, mono_now() + 2s);
    ASSERT_TRUE(r9) << r9.error().message;
    EXPECT_NEAR(r9->x_deg, -0.75, 1e-9);
    EXPECT_NEAR(r9->y_deg, -0.5, 1e-9);
  }
  EXPECT_EQ((*sim)->clients_accepted(), 2);
  sim->reset();
  struct stat st {};
  EXPECT_NE(::stat((dir / "c").c_str(), &st), 0) << "socket file left behind";
}

}  // namespace
}  // namespace plumb::sim
