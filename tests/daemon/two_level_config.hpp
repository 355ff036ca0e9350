// SPDX-License-Identifier: Apache-2.0
// Shared by the pipeline tests: a raw-reading maker and one tower (A_T = 30 deg), two levels;
// sensor s1 at L1 mapped X = -dev_y, Y = +dev_x and mounted at yaw 90 deg; s2 at L2 straight.
#pragma once

#include <cstdint>
#include <string>

#include "plumb/reading.hpp"
#include "tower_toml.hpp"

namespace plumb::daemon::test {

// s1 at L1: X = -dev_y, Y = +dev_x, nominal yaw 90 deg; s2 at L2 straight. `extra1` and
// `extra2` are appended to the sensors' tables.
inline std::string config_text(const std::string& extra1, const std::string& extra2) {
  return R"(
[tower]
id = "t"
x_azimuth_deg = 30.0
height_m = 50.0
[[level]]
name = "L1"
height_m = 20.0
[[level]]
name = "L2"
height_m = 40.0
[[bus]]
name = "b0"
protocol = "modbus-rtu"
device = "/dev/null"
)" + plumb::testing::sensor_table_toml("s1", "b0", "L1", 1) +
         "x = \"-dev_y\"\ny = \"+dev_x\"\nyaw_deg = 90.0\n" + extra1 + "\n" +
         plumb::testing::sensor_table_toml("s2", "b0", "L2", 2) + extra2;
}

// A raw reading of sensor `id` at monotonic time mono_ns (UTC a fixed epoch later).
inline plumb::RawReading reading(const char* id, double x, double y, std::int64_t mono_ns) {
  plumb::RawReading r;
  r.sensor_id = id;
  r.x_deg = x;
  r.y_deg = y;
  r.time.mono_ns = mono_ns;
  r.time.utc_ns = 1'700'000'000'000'000'000 + mono_ns;
  return r;
}

}  // namespace plumb::daemon::test
