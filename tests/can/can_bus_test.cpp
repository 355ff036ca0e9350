// SPDX-License-Identifier: Apache-2.0
// CAN buses over a socketpair against CanSensorSim: CiA 410 set-up, SYNC / event timer,
// heartbeat loss, EMCY, reboot; J1939 averaging and address filtering; the poller on top.
#include "plumb/drivers/can_bus.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <ctime>
#include <iostream>

#include "plumb/drivers/can_cia410.hpp"
#include "plumb/drivers/can_sim.hpp"
#include "plumb/poller/bus_poller.hpp"
#include "plumb/time.hpp"

namespace plumb::drivers {
namespace {

void sleep_ms(std::int64_t ms) {
  timespec ts{static_cast<time_t>(ms / 1000), static_cast<long>((ms % 1000) * kNsPerMs)};
  while (nanosleep(&ts, &ts) != 0 && errno == EINTR) {
  }
}

MonoTime in_ms(std::int64_t ms) { return mono_now() + Millis(ms); }

struct Rig {
  std::unique_ptr<CanSensorSim> sim;
  std::unique_ptr<Bus> bus;
};

Rig canopen_rig(CanBusOptions o, std::vector<CanSensorSim::CanopenNode> nodes,
                std::vector<int> bus_nodes) {
  auto pair = CanChannel::socket_pair();
  EXPECT_TRUE(pair.has_value());
  Rig rig;
  rig.sim = std::make_unique<CanSensorSim>(std::move(pair->second));
  for (const auto& n : nodes) rig.sim->add(n);
  o.protocol = std::string(kProtocolCanopen);
  auto bus = make_can_bus(o, std::move(pair->first));
  EXPECT_TRUE(bus.has_value()) << bus.error().message;
  rig.bus = std::move(*bus);
  for (int id : bus_nodes) {
    SensorOptions so;
    so.id = "node" + std::to_string(id);
    so.driver = std::string(kDriverCia410);
    so.address = id;
    auto r = rig.bus->add_sensor(so);
    EXPECT_TRUE(r.has_value()) << r.error().message;
  }
  rig.sim->start();
  return rig;
}

CanSensorSim::CanopenNode node5() {
  CanSensorSim::CanopenNode n;
  n.node = 5;
  n.resolution_mdeg = 10;
  n.long_deg = 1.23;
  n.lateral_deg = -4.56;
  n.heartbeat_ms = 30;
  return n;
}

TEST(CanopenBus, SdoSetUpThenSyncDrivenReadings) {
  CanBusOptions o;
  o.heartbeat_timeout_ms = 200;
  auto rig = canopen_rig(o, {node5()}, {5});
  auto r = rig.bus->poll(0, in_ms(300));
  ASSERT_TRUE(r.has_value()) << r.error().message;
  EXPECT_EQ(r->sensor_id, "node5");
  EXPECT_NEAR(r->x_deg, 1.23, 1e-9);
  EXPECT_NEAR(r->y_deg, -4.56, 1e-9);
  auto c = rig.sim->counters();
  EXPECT_EQ(c.sdo_requests, 2);  // upload 0x6000, download 0x1800 sub 2 = 0x01
  EXPECT_EQ(c.nmt_commands, 1);
  EXPECT_EQ(c.syncs, 1);
  rig.sim->set_slope(5, -0.01, 327.67);
  auto r2 = rig.bus->poll(0, in_ms(100));
  ASSERT_TRUE(r2.has_value()) << r2.error().message;
  EXPECT_NEAR(r2->x_deg, -0.01, 1e-9);
  EXPECT_NEAR(r2->y_deg, 327.67, 1e-9);
  EXPECT_EQ(rig.sim->counters().syncs, 2);
  EXPECT_EQ(rig.sim->counters().sdo_requests, 2) << "set-up runs once";
}

TEST(CanopenBus, EventTimerConfiguredBySdoDeliversAtTheRate) {
  CanBusOptions o;
  o.trigger = TpdoTrigger::event_timer;
  o.event_timer_ms = 40;
  auto rig = canopen_rig(o, {node5()}, {5});
  auto first = rig.bus->poll(0, in_ms(300));
  ASSERT_TRUE(first.has_value()) << first.error().message;
  const auto t0 = rig.sim->counters().tpdos;
  sleep_ms(400);
  const auto sent = rig.sim->counters().tpdos - t0;
  std::cout << "[ measure ] event timer 40 ms: " << sent << " TPDO1 in 400 ms\n";
  EXPECT_GE(sent, 6);  // 400 ms / 40 ms, less scheduling noise on a loaded machine
  EXPECT_LE(sent, 11);
  EXPECT_EQ(rig.sim->counters().syncs, 0);
  EXPECT_EQ(rig.sim->counters().sdo_requests, 3);  // 0x6000, 0x1800 sub 2 = 0xFE, sub 5 = 40
  EXPECT_TRUE(rig.bus->poll(0, in_ms(100)).has_value());
}

TEST(CanopenBus, HeartbeatLossFailsThePollAndRecovers) {
  CanBusOptions o;
  o.heartbeat_timeout_ms = 100;
  auto rig = canopen_rig(o, {node5()}, {5});
  ASSERT_TRUE(rig.bus->poll(0, in_ms(300)).has_value());
  rig.sim->set_heartbeat(5, false);
  sleep_ms(160);
  auto lost = rig.bus->poll(0, in_ms(50));
  ASSERT_FALSE(lost.has_value());
  EXPECT_EQ(lost.error().code, DriverErrc::timeout);
  EXPECT_NE(lost.error().message.find("heartbeat lost"), std::string::npos) << lost.error().message;
  rig.sim->set_heartbeat(5, true);
  sleep_ms(60);
  auto back = rig.bus->poll(0, in_ms(100));
  ASSERT_TRUE(back.has_value()) << back.error().message;
  EXPECT_NE(back->quality & kQualityRecovered, 0u);
}

TEST(CanopenBus, EmergencyFailsOnePollWithItsCode) {
  auto rig = canopen_rig({}, {node5()}, {5});
  ASSERT_TRUE(rig.bus->poll(0, in_ms(300)).has_value());
  rig.sim->send_emcy(5, 0x5000, 0x81);
  sleep_ms(20);
  auto e = rig.bus->poll(0, in_ms(100));
  ASSERT_FALSE(e.has_value());
  EXPECT_NE(e.error().message.find("EMCY 0x5000"), std::string::npos) << e.error().message;
  EXPECT_TRUE(rig.bus->poll(0, in_ms(100)).has_value());
}

TEST(CanopenBus, RebootedNodeIsSetUpAgain) {
  auto rig = canopen_rig({}, {node5()}, {5});
  ASSERT_TRUE(rig.bus->poll(0, in_ms(300)).has_value());
  rig.sim->reboot(5);
  sleep_ms(60);
  auto r = rig.bus->poll(0, in_ms(300));
  ASSERT_TRUE(r.has_value()) << r.error().message;
  EXPECT_EQ(rig.sim->counters().nmt_commands, 2);
  EXPECT_EQ(rig.sim->counters().sdo_requests, 4);
}

TEST(CanopenBus, SilentNodeTimesOutAndOthersAreFiltered) {
  CanSensorSim::CanopenNode six = node5();
  six.node = 6;
  auto rig = canopen_rig({}, {node5(), six}, {9, 5});
  auto r = rig.bus->poll(0, in_ms(150));
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, DriverErrc::timeout);
  EXPECT_NE(r.error().message.find("no SDO reply from node 9"), std::string::npos)
      << r.error().message;
  auto five = rig.bus->poll(1, in_ms(300));
  ASSERT_TRUE(five.has_value()) << five.error().message;
  EXPECT_NEAR(five->x_deg, 1.23, 1e-9);
}

TEST(CanopenBus, ConfigurationErrorsNameTheValidChoices) {
  auto pair = CanChannel::socket_pair();
  CanBusOptions o;
  o.protocol = "canopen";
  auto bus = make_can_bus(o, std::move(pair->first)).value();
  SensorOptions so;
  so.id = "x";
  so.driver = "cia411";
  so.address = 5;
  auto e = bus->add_sensor(so);
  ASSERT_FALSE(e.has_value());
  EXPECT_NE(e.error().message.find("cia410"), std::string::npos);
  so.driver = "cia410";
  so.address = 128;
  EXPECT_FALSE(bus->add_sensor(so).has_value());
  o.protocol = "devicenet";
  EXPECT_NE(make_can_bus(o).error().message.find("canopen, j1939"), std::string::npos);
  EXPECT_FALSE(can_protocol_of("nope").has_value());
  EXPECT_EQ(*can_protocol_of("j1939-ssi2"), "j1939");
}

TEST(J1939Bus, AveragesTenMillisecondFramesWithTheirSpread) {
  auto pair = CanChannel::socket_pair();
  ASSERT_TRUE(pair.has_value());
  CanSensorSim sim(std::move(pair->second));
  sim.add(CanSensorSim::J1939Sensor{0x80, false, 1.0, -2.5, 0.01, 10});
  sim.add(CanSensorSim::J1939Sensor{0x81, true, -3.25, 7.5, 0.0, 10});
  sim.add(CanSensorSim::J1939Sensor{0x90, false, 50.0, 50.0, 0.0, 10});  // not ours
  CanBusOptions o;
  o.protocol = "j1939";
  auto bus = make_can_bus(o, std::move(pair->first)).value();
  for (auto [id, drv, sa] :
       {std::tuple{"ssi", kDriverJ1939Ssi, 0x80}, std::tuple{"ssi2", kDriverJ1939Ssi2, 0x81}}) {
    SensorOptions so;
    so.id = id;
    so.driver = std::string(drv);
    so.address = sa;
    ASSERT_TRUE(bus->add_sensor(so).has_value());
  }
  sim.start();
  sleep_ms(200);
  auto a = bus->poll(0, in_ms(100));
  auto b = bus->poll(1, in_ms(100));
  ASSERT_TRUE(a.has_value()) << a.error().message;
  ASSERT_TRUE(b.has_value()) << b.error().message;
  EXPECT_NEAR(a->x_deg, 1.0, 0.0021);  // an odd count leaves one +-0.01 unpaired / n
  EXPECT_NEAR(a->y_deg, -2.5, 0.0021);
  EXPECT_NEAR(a->x_spread_deg, 0.01, 0.002);
  EXPECT_NE(a->quality & kQualityAveraged, 0u);
  EXPECT_NEAR(b->x_deg, -3.25, 1e-4);
  EXPECT_NEAR(b->y_deg, 7.5, 1e-4);
  EXPECT_NEAR(b->x_spread_deg, 0.0, 1e-6);
  const long frames = sim.counters().j1939_frames;
  std::cout << "[ measure ] J1939: " << frames << " frames from 3 sensors in ~200 ms\n";
  sim.stop();
}

TEST(CanPoller, PollerRunsACanopenBusAtItsInterval) {
  auto rig = canopen_rig({}, {node5()}, {5});
  poller::PollerOptions po;
  po.name = "can";
  po.transaction_deadline_ms = 100;
  poller::SensorPlan plan;
  plan.interval_ms = 50;
  auto made = poller::BusPoller::create(std::move(rig.bus), po, {plan});
  ASSERT_TRUE(made.has_value());
  (*made)->start();
  sleep_ms(520);
  (*made)->stop();
  std::vector<RawReading> rs;
  (*made)->readings().drain(rs);
  EXPECT_GE(rs.size(), 7u);  // 520 ms / 50 ms, less scheduling noise
  EXPECT_LE(rs.size(), 12u);
  for (const auto& r : rs) EXPECT_NEAR(r.x_deg, 1.23, 1e-9);
  EXPECT_EQ((*made)->status()[0].state, poller::SensorState::ok);
}

TEST(CanRaw, RealInterfaceOrSkip) {
  auto ch = CanChannel::open_raw("can0", {});
  if (!ch) GTEST_SKIP() << "no CAN interface here: " << ch.error().message;
  EXPECT_TRUE(ch->valid());
}

}  // namespace
}  // namespace plumb::drivers

namespace plumb::drivers {
namespace {

using namespace std::chrono_literals;

// The plumbsim path: a simulated segment served on a unix socket, the bus on "unix:PATH".
TEST(CanUnixSegment, BusConnectsToASimulatorByPath) {
  const std::string path = std::string(PLUMB_BINARY_DIR) + "/can-segment-test.sock";
  auto listener = CanChannel::listen_unix(path);
  ASSERT_TRUE(listener.has_value()) << listener.error().message;
  CanBusOptions o;
  o.protocol = "canopen";
  o.interface = "unix:" + path;
  auto bus = make_can_bus(o).value();
  SensorOptions so;
  so.id = "node5";
  so.driver = "cia410";
  so.address = 5;
  ASSERT_TRUE(bus->add_sensor(so).has_value());
  ASSERT_TRUE(bus->open().has_value());  // connects; the listener's backlog holds it
  auto end = CanChannel::accept_unix(*listener, mono_now() + 1s);
  ASSERT_TRUE(end.has_value()) << end.error().message;
  CanSensorSim sim(std::move(*end));
  sim.add(node5());
  sim.start();
  auto r = bus->poll(0, in_ms(300));
  ASSERT_TRUE(r.has_value()) << r.error().message;
  EXPECT_NEAR(r->x_deg, 1.23, 1e-9);
  sim.stop();
  ::unlink(path.c_str());
}

}  // namespace
}  // namespace plumb::drivers
