// SPDX-License-Identifier: Apache-2.0
// Test support: the pieces of plumbd.toml the system tests write (docs/config.md), so that
// a test states only what is particular to it.
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace plumb::testing {

// [tower] `id` (x_azimuth_deg = 0.0, height_m = 30.0) and one [[level]] per (name, height_m).
std::string tower_toml(const std::string& id,
                       const std::vector<std::pair<std::string, double>>& levels = {{"L1", 10.0}});

// [[bus]] `name`, protocol modbus-rtu on `device` at 115200 baud with `response_timeout_ms`;
// `extra` (whole lines) ends the table.
std::string modbus_bus_toml(const std::string& device, const std::string& extra = "",
                            int response_timeout_ms = 200, const std::string& name = "bus0");

// The byte and turnaround times most modbus tests give their bus.
inline const std::string kBusTimings = "byte_timeout_ms = 50\nturnaround_ms = 5\n";

// [[sensor]] `id` on `bus` at `level`, a `driver` at `address`: only the keys without a
// default (docs/config.md); the table's other keys may follow.
std::string sensor_table_toml(const std::string& id, const std::string& bus,
                              const std::string& level, int address,
                              const std::string& driver = "jingyan-tll90s");

// [[sensor]] `id` on `bus` at `level`, a `driver` at `address` polled every `poll_interval_ms`;
// `extra` (whole lines) ends the table.
std::string sensor_toml(const std::string& id, int address, int poll_interval_ms = 200,
                        const std::string& level = "L1",
                        const std::string& driver = "jingyan-tll90s", const std::string& extra = "",
                        const std::string& bus = "bus0");

// [storage] on `db_path` and [socket] on `socket_path`; `storage_extra` (whole lines, e.g.
// "batch_max_ms = 100\n") ends the storage table.
std::string storage_socket_toml(const std::string& db_path, const std::string& socket_path,
                                const std::string& storage_extra = "");

// [[alarm]] `id` of `kind` (tilt, disagreement, ...) on `level` with `alarm_limit`,
// `window_s` and `persistence_s` (docs/alarms.md); `extra` (whole lines) ends the table.
std::string alarm_toml(const std::string& id, const std::string& kind, const std::string& level,
                       double alarm_limit, double window_s, double persistence_s,
                       const std::string& extra = "");

// A plumbsim scenario (sim/README.md): bus0 at 115200 baud (turnaround 2 ms) with the sensor
// objects `sensors_json` (comma-separated JSON objects).
std::string one_bus_scenario_json(int seed, const std::string& sensors_json);

// A plumbsim scenario (sim/README.md): bus0 at 115200 baud, two JingYan sensors "a"
// (address 1, tilt 0.01/0.02 deg) and "b" (address 2, 0.03/0.04 deg), no noise.
std::string scenario_ab_json(int seed);

// The buses and sensors of two_bus_scenario_json: [[bus]] bus0 and bus1 on dir/bus/bus<b>
// (response_timeout_ms = 100, `bus_extra` lines), then sensors "s<b><i>" on level L1 polled
// every `poll_interval_ms`.
std::string two_bus_sensors_toml(const std::string& bus_dir, int per_bus, int poll_interval_ms,
                                 const std::string& bus_extra);

// A configuration for scenario_ab_json: tower `tower_id` with level L1, bus0 on
// bus_dir/bus0 (kBusTimings), sensors a and b polled every 100 ms, storage on `db_path`
// (batch_max_ms = 100) and the socket on `socket_path`.
std::string ab_config_toml(const std::string& tower_id, const std::string& bus_dir,
                           const std::string& socket_path, const std::string& db_path);

// A plumbsim scenario of two buses, bus0 and bus1 at 115200 baud (turnaround 1 ms), each with
// `per_bus` JingYan sensors "s<bus><i>" at addresses i = 1.., tilt 0.01 i / -0.02 i deg.
std::string two_bus_scenario_json(int seed, int per_bus);

}  // namespace plumb::testing
