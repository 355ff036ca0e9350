// SPDX-License-Identifier: Apache-2.0
// plumbsim library tests: scenario maths, the devices' own encoders, scenario files, faults.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "plumb/sim/devices.hpp"
#include "plumb/sim/scenario.hpp"
#include "plumb/sim/scenario_json.hpp"
#include "plumb/sim/sim_bus.hpp"

namespace plumb::sim {
namespace {

using Bytes = std::vector<std::uint8_t>;

TEST(Scenario, YawNinetySwapsAxesAsConventionsSay) {
  // conventions.md §5: psi = +90 deg puts x_S along y_T; the sensor reads X = Y_T, Y = -X_T.
  SensorSpec s;
  s.tilt.x_deg = 0.3;
  s.tilt.y_deg = -0.1;
  s.mount.yaw_deg = 90.0;
  const Truth t = truth_at(s, 0, 0.0);
  EXPECT_NEAR(t.sx_deg, -0.1, 1e-12);
  EXPECT_NEAR(t.sy_deg, -0.3, 1e-12);
}

TEST(Scenario, MountingOffsetAddsInTheSineDomain) {
  SensorSpec s;
  s.tilt.x_deg = 1.0;
  s.mount.offset_x_deg = 0.5;
  s.mount.offset_y_deg = -0.25;
  const Truth t = truth_at(s, 0, 0.0);
  const double k = 3.14159265358979323846 / 180.0;
  EXPECT_NEAR(std::sin(t.sx_deg * k), std::sin(1.0 * k) + std::sin(0.5 * k), 1e-12);
  EXPECT_NEAR(std::sin(t.sy_deg * k), std::sin(-0.25 * k), 1e-12);
}

TEST(Scenario, DriftSwayThermalAndDeviceAxes) {
  SensorSpec s;
  s.tilt.drift_x_deg_per_h = 0.01;
  s.tilt.sway_amplitude_deg = 0.02;
  s.tilt.sway_period_s = 4.0;
  s.tilt.sway_direction_deg = 90.0;  // along y_T
  s.device_x = "-Y";
  s.device_y = "+X";
  const Truth t = truth_at(s, 0, 3600.0 + 1.0);  // a quarter sway period after an hour
  EXPECT_NEAR(t.xt_deg, 0.01 * 3601.0 / 3600.0, 1e-12);
  EXPECT_NEAR(t.yt_deg, 0.02, 1e-9);
  EXPECT_NEAR(t.device_x_deg, -t.sy_deg, 1e-15);
  EXPECT_NEAR(t.device_y_deg, t.sx_deg, 1e-15);
  SensorSpec th;
  th.tilt.thermal_amplitude_deg = 0.05;
  th.tilt.thermal_peak_hour_utc = 14.0;
  th.temperature.mean_c = 10;
  th.temperature.amplitude_c = 5;
  const std::int64_t peak_ns = 14LL * 3600 * 1'000'000'000;
  const Truth p = truth_at(th, peak_ns, 0.0);
  EXPECT_NEAR(p.xt_deg, 0.05, 1e-12);
  EXPECT_NEAR(p.temperature_c, 15.0, 1e-12);
}

TEST(SimEncoders, ReproduceTheCheckedFramesOfDevicesMd) {
  // docs/devices.md §2: the simulator's own encoders must produce the manuals' frames exactly.
  const auto lis = *find_profile("bewis-lis344");
  EXPECT_EQ(
      bcd_reply(lis, 0, 0x04, {-26.80, 33.65, 0}),
      (Bytes{0x77, 0x0D, 0x00, 0x84, 0x10, 0x26, 0x80, 0x00, 0x33, 0x65, 0x00, 0x00, 0x00, 0xDF}));
  const auto bwm = *find_profile("bewis-bwm826");
  EXPECT_EQ(bcd_reply(bwm, 0, 0x04, {2.0130, -0.5120, 0}),
            (Bytes{0x77, 0x11, 0x00, 0x00, 0x84, 0x00, 0x02, 0x01, 0x30, 0x10, 0x00, 0x51, 0x20,
                   0x00, 0x00, 0x00, 0x00, 0x49}));
  const auto rion = *find_profile("rion-sca126t");
  EXPECT_EQ(
      bcd_reply(rion, 0, 0x04, {-2.87, -0.85, 15.922}),
      (Bytes{0x68, 0x0D, 0x00, 0x84, 0x10, 0x02, 0x87, 0x10, 0x00, 0x85, 0x01, 0x59, 0x22, 0x3B}));
  // docs/devices.md §1 request CRCs through the simulator's own CRC.
  const Bytes req{0x50, 0x03, 0x00, 0x3D, 0x00, 0x02};
  EXPECT_EQ(sim_crc16(req), 0x4658);
}

TEST(SimEncoders, ModbusRegistersOfThePresets) {
  SensorSpec w;
  w.preset = "witmotion-wt901c-485";
  const auto r = modbus_reply(w, 0x50, 0x03, 0x3D, 4, {1.40625, -1.40625, 25.34});
  // 0x0100, 0xFF00 (= +-256/32768*180), yaw 0, temperature 2534 (0.01 degC).
  EXPECT_EQ(Bytes(r.begin(), r.begin() + 11),
            (Bytes{0x50, 0x03, 0x08, 0x01, 0x00, 0xFF, 0x00, 0x00, 0x00, 0x09, 0xE6}));
  SensorSpec j;
  j.preset = "jingyan-tll90s";
  const auto q = modbus_reply(j, 0x01, 0x03, 0x66, 4, {-12.345, 70.0, 0});
  EXPECT_EQ(Bytes(q.begin(), q.begin() + 11),
            (Bytes{0x01, 0x03, 0x08, 0xFF, 0xFF, 0xCF, 0xC7, 0x00, 0x01, 0x11, 0x70}));
  // Function 0x04 on a holding-register device: exception 01 (MB App Protocol §7).
  const auto e = modbus_reply(j, 0x01, 0x04, 0x66, 4, {});
  EXPECT_EQ(e[1], 0x84);
  EXPECT_EQ(e[2], 0x01);
}

TEST(ScenarioFile, ParsesTheExampleTower) {
  auto t = load_scenario(std::string(PLUMB_SOURCE_DIR) + "/sim/scenarios/tower3.json");
  ASSERT_TRUE(t) << t.error().message;
  ASSERT_EQ(t->buses.size(), 2u);
  std::size_t sensors = 0;
  for (const auto& b : t->buses) sensors += b.sensors.size();
  EXPECT_EQ(sensors, 4u);
}

TEST(ScenarioFile, UnknownKeysAreErrorsNamingThePlace) {
  auto t =
      parse_scenario(R"({"buses":[{"sensors":[{"id":"a","preset":"bewis-lis344","tlt":{}}]}]})");
  ASSERT_FALSE(t);
  EXPECT_NE(t.error().message.find("buses[0].sensors[0]"), std::string::npos) << t.error().message;
  EXPECT_NE(t.error().message.find("tlt"), std::string::npos);
  auto k = parse_scenario(
      R"({"buses":[{"sensors":[{"id":"a","preset":"bewis-lis344","faults":[{"kind":"fire"}]}]}]})");
  ASSERT_FALSE(k);
  auto bad = SimBus::create(BusSpec{"b", 9600, 'N', 8, 1, false, 0, {SensorSpec{}}, {}, {}}, 1);
  EXPECT_FALSE(bad);  // empty preset
}

TEST(SimBus, MixedFamiliesAndDuplicateAddressesAreRejected) {
  SensorSpec a;
  a.id = "a";
  a.preset = "bewis-lis344";
  SensorSpec b = a;
  b.id = "b";
  BusSpec spec;
  spec.sensors = {a, b};
  EXPECT_FALSE(SimBus::create(spec, 1));  // both at address 0
  b.preset = "jingyan-tll90s";
  spec.sensors = {a, b};
  EXPECT_FALSE(SimBus::create(spec, 1));  // Modbus and BCD on one bus
}

}  // namespace
}  // namespace plumb::sim
