// SPDX-License-Identifier: Apache-2.0
// plumbctl probe --sensor ID: the bus settings, driver, address, axis mapping, yaw, bracket
// and temperature coefficients of one configured sensor (plumbd's configuration), and its
// active calibration from plumbd's database when that can be read, so that each reading is
// also shown as the mapped sensor X/Y (docs/conventions.md §4) and the corrected tower tilt
// xt/yt (§5, §6), exactly as plumbd computes them (plumb::daemon's sensor_setup).
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "plumb/drivers/can_bus.hpp"
#include "plumb/drivers/driver.hpp"
#include "plumb/model/apply.hpp"
#include "plumb/result.hpp"

namespace plumbctl {

struct ProbeSensor {
  bool can = false;
  plumb::drivers::BusOptions bus;         // serial buses
  plumb::drivers::CanBusOptions can_bus;  // CAN buses
  plumb::drivers::SensorOptions sensor;
  std::optional<plumb::model::ApplyPlan> plan;  // always set by probe_sensor_from_config
  std::int64_t calibration_id = 0;              // 0: none
  std::string calibration_note;                 // why none, when the database could not say
  std::string describe;  // "sensor L1-wit on bus rs485-a (/dev/ttyUSB0, 9600 8N1), ..."
};

// $PLUMB_CONFIG, else /etc/plumb/plumbd.toml.
std::string default_config_path();

// Errors name every problem of the file (FILE:LINE) or the unknown sensor with the known ones.
plumb::Result<ProbeSensor> probe_sensor_from_config(const std::string& config_path,
                                                    const std::string& sensor_id);

}  // namespace plumbctl
