// SPDX-License-Identifier: Apache-2.0
// The section readers of plumbd's configuration and the cross-section checks, each in its
// own file (tower_reader.cpp, bus_reader.cpp, sensor_reader.cpp, settings_reader.cpp,
// cross_check.cpp); config.cpp's parse calls them in file order. Private to plumb::config.
#pragma once

#include "plumb/config/config.hpp"
#include "problems.hpp"
#include "toml_reader.hpp"

namespace plumb::config::detail {

// Where an item (Level, Bus, Sensor) was written: its table's header line, its key
// ("bus[0]") and the line of every key, for problems reported later (line_of_key).
template <class Item>
void locate(const TableReader& r, Item& item) {
  item.line = r.line();
  item.key = r.prefix();
  item.key_lines = r.key_lines();
}

// [tower] (required).
void read_tower(TableReader& root, Config& c, Problems& problems);
// One [[level]] table.
void read_level(TableReader& r, Config& c, Problems& problems);
// One [[bus]] table: serial or CAN settings and its optional [bus.gpio].
void read_bus(TableReader& r, Config& c, Problems& problems);
// One [[sensor]] table, checked against its driver's preset as the daemon resolves it.
void read_sensor(TableReader& r, Config& c, Problems& problems);
// [uplink], [storage], [socket], [calibration] and [logging], each optional.
void read_sections(TableReader& root, Config& c, Problems& problems);
// Cross-section checks: references, duplicates, addresses, bus capacity.
void cross_check(const Config& c, Problems& problems);

}  // namespace plumb::config::detail
