// SPDX-License-Identifier: Apache-2.0
// The libgpiod 1.6 chip handle and line lookup shared by the output lines (gpio_gpiod.cpp)
// and the edge inputs (gpio_edge_gpiod.cpp) (docs/devices.md §6). Private to drivers/.
#pragma once

#include <fmt/format.h>
#include <gpiod.h>

#include <cerrno>
#include <cstring>
#include <memory>
#include <string>
#include <utility>

#include "plumb/drivers/driver.hpp"

namespace plumb::drivers::detail {

struct ChipCloser {
  void operator()(gpiod_chip* c) const noexcept { gpiod_chip_close(c); }
};
using Chip = std::unique_ptr<gpiod_chip, ChipCloser>;

// Opens `chip` (name, path or label: gpiod_chip_open_lookup) and finds its line `offset`;
// the line is owned by the chip. `name` is the line's name in the messages.
inline DriverResult<std::pair<Chip, gpiod_line*>> find_gpio_line(const std::string& chip_name,
                                                                 unsigned offset,
                                                                 const std::string& name) {
  Chip chip(gpiod_chip_open_lookup(chip_name.c_str()));
  if (!chip)
    return driver_fail(DriverErrc::port_unavailable, fmt::format("{}: no GPIO chip '{}': {}", name,
                                                                 chip_name, std::strerror(errno)));
  gpiod_line* line = gpiod_chip_get_line(chip.get(), offset);
  if (line == nullptr)
    return driver_fail(DriverErrc::port_unavailable,
                       fmt::format("{}: chip {} has no line {}: {}", name, chip_name, offset,
                                   std::strerror(errno)));
  return std::pair<Chip, gpiod_line*>{std::move(chip), line};
}

}  // namespace plumb::drivers::detail
