// SPDX-License-Identifier: Apache-2.0
// The libgpiod 1.6 implementation of OutputLine (docs/devices.md §6; the 2.x API differs).
#pragma once

#include <memory>
#include <string>

#include "plumb/drivers/gpio.hpp"

namespace plumb::drivers {

struct GpioLineConfig {
  std::string chip = "gpiochip0";  // name, /dev path, label or number (gpiod_chip_open_lookup)
  unsigned offset = 0;
  bool active_low = false;      // the electrical level of "active" is low
  bool initial_active = false;  // level requested with the line (a power switch: true)
  std::string consumer = "plumb";
  std::string name;  // for logs and events; defaults to chip:offset
};

// Requests the line as an output. port_unavailable when the chip or line does not exist,
// port_busy when another consumer holds the line.
DriverResult<std::unique_ptr<OutputLine>> open_gpio_line(const GpioLineConfig& config);

// Whether any /dev/gpiochip* exists (tests skip without one: no gpio-sim here).
bool gpio_chip_present() noexcept;

}  // namespace plumb::drivers
