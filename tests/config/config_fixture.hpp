// SPDX-License-Identifier: Apache-2.0
// Shared by the config tests: a minimal valid configuration and its first error message.
#pragma once

#include <string>

#include "plumb/config/config.hpp"
#include "tower_toml.hpp"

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

)" + plumb::testing::sensor_table_toml("s1", "b0", "L1", 1);

// kBase with its first `from` replaced by `to` (std::out_of_range when kBase has no `from`).
inline std::string base_with(const std::string& from, const std::string& to) {
  std::string text = kBase;
  text.replace(text.find(from), from.size(), to);
  return text;
}

inline std::string errors_of(const std::string& text) {
  auto r = parse(text, "t.toml");
  if (r) return "<no error>";
  return r.error().message();
}

}  // namespace plumb::config::test
