// SPDX-License-Identifier: Apache-2.0
// Cross-section checks of a parsed configuration: references between sections, names
// defined twice, two sensors at one address, and bus capacity (bus_capacity.cpp).
#include <fmt/format.h>

#include <cstdint>
#include <map>
#include <set>
#include <string>
#include <utility>

#include "plumb/drivers/presets.hpp"
#include "readers.hpp"

namespace plumb::config::detail {

// Cross-section checks: references, duplicates, addresses, bus capacity.
void cross_check(const Config& c, Problems& problems) {
  std::set<std::string> names;
  for (const auto& l : c.levels) {
    if (l.name.empty()) continue;  // reported as missing
    if (!names.insert(l.name).second) {
      problems.add(line_of_key(l, "name"), l.key + ".name",
                   fmt::format("level '{}' defined twice", l.name));
    }
    if (c.tower.height_m > 0.0 && l.height_m > c.tower.height_m) {
      problems.add(line_of_key(l, "height_m"), l.key + ".height_m",
                   fmt::format("level '{}' at {} m is above the tower height {} m", l.name,
                               l.height_m, c.tower.height_m));
    }
  }
  names.clear();
  for (const auto& b : c.buses) {
    if (b.name.empty()) continue;
    if (!names.insert(b.name).second) {
      problems.add(line_of_key(b, "name"), b.key + ".name",
                   fmt::format("bus '{}' defined twice", b.name));
    }
  }
  names.clear();
  std::map<std::pair<std::string, std::int64_t>, std::string> addresses;
  std::map<std::string, double> load;  // bus -> fraction of time busy
  for (const auto& s : c.sensors) {
    if (s.id.empty() || s.bus.empty()) continue;  // reported as missing
    if (!names.insert(s.id).second) {
      problems.add(line_of_key(s, "id"), s.key + ".id",
                   fmt::format("sensor '{}' defined twice", s.id));
    }
    const Bus* bus = c.find_bus(s.bus);
    if (bus == nullptr) {
      problems.add(line_of_key(s, "bus"), s.key + ".bus",
                   fmt::format("sensor '{}' is on bus '{}', which is not defined", s.id, s.bus));
      continue;
    }
    if (!s.level.empty() && c.find_level(s.level) == nullptr) {
      problems.add(
          line_of_key(s, "level"), s.key + ".level",
          fmt::format("sensor '{}' is at level '{}', which is not defined", s.id, s.level));
    }
    auto proto = drivers::protocol_of(s.driver.driver);
    if (!proto) proto = drivers::can_protocol_of(s.driver.driver);
    if (proto && !bus->protocol.empty() && *proto != bus->protocol) {
      problems.add(line_of_key(s, "driver"), s.key + ".driver",
                   fmt::format("driver '{}' speaks {}, but bus '{}' is {}", s.driver.driver, *proto,
                               bus->name, bus->protocol));
    }
    // An address key misspelt ("adress") leaves the driver's default address, which is not
    // what the file meant: no second error about another sensor having it.
    const bool address_unknown =
        s.key_lines.count("address") == 0 && problems.misspelt(s.key, "address");
    if (s.resolved_address >= 0 && !address_unknown) {
      auto [it, fresh] = addresses.try_emplace({s.bus, s.resolved_address}, s.id);
      if (!fresh) {
        problems.add(line_of_key(s, "address"), s.key + ".address",
                     fmt::format("sensors '{}' and '{}' both use address {} on bus '{}'",
                                 it->second, s.id, s.resolved_address, s.bus));
      }
    }
    if (!is_can_protocol(bus->protocol)) {
      load[s.bus] += estimated_transaction_ms(*bus) / static_cast<double>(s.poll_interval_ms);
    }
  }
  for (const auto& [bus_name, fraction] : load) {
    if (fraction > 1.0) {
      const Bus* bus = c.find_bus(bus_name);
      problems.add(
          line_of_key(*bus, "baud"), bus->key + ".baud",
          fmt::format("bus '{}' cannot serve its sensors' poll intervals: they need "
                      "{:.0f} % of the bus time at {} baud (estimated from frame "
                      "sizes and turnaround_ms = {}); lengthen poll_interval_ms",
                      bus_name, fraction * 100.0, bus->options.serial.baud, bus->turnaround_ms));
    }
  }
}

}  // namespace plumb::config::detail
