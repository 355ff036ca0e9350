// SPDX-License-Identifier: Apache-2.0
// Shared by the config tests: a minimal valid configuration and its first error message.
#pragma once

#include <string>

#include "plumb/config/config.hpp"

namespace plumb::config::test {

// A minimal valid file; tests append or replace parts of it.
inline const std::string kBase = R"(
[tower]
id = "t1"
x_azimuth_deg = 10.0
height_m = 50

[[level]]
name = "L1"
height_m = 25.0

[[bus]]
name = "b0"
protocol = "modbus-rtu"
device = "/dev/ttyUSB0"
baud = 9600

[[sensor]]
id = "s1"
bus = "b0"
level = "L1"
driver = "jingyan-tll90s"
address = 1
)";

inline std::string errors_of(const std::string& text) {
  auto r = parse(text, "t.toml");
  if (r) return "<no error>";
  return r.error().message();
}

}  // namespace plumb::config::test
