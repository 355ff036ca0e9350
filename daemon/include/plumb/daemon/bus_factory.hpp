// SPDX-License-Identifier: Apache-2.0
// Builds one configured bus for plumbd: the driver bus (serial or CAN), its GPIO lines and poller.
//
// Serial buses (modbus-rtu, bcd) open their port through drivers::make_bus; CAN buses
// (canopen, j1939) through drivers::make_can_bus on the configured interface — "can0" is a
// CAN_RAW socket, "unix:PATH" a simulated segment (plumbsim) carrying struct can_frame
// records. A [bus.gpio] section adds libgpiod lines (docs/devices.md §6): de_re_line drives the
// RS-485 transceiver's DE/RE through BusOptions::direction (for UARTs without kernel RS-485
// mode), power_line is the load switch the poller cycles for the bus's sensors
// (poller::PowerSwitchPlan). The line opener is a parameter so that tests run this wiring
// with drivers::FakeOutputLine (no gpio-sim here).
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "plumb/config/config.hpp"
#include "plumb/drivers/gpio.hpp"
#include "plumb/drivers/gpio_gpiod.hpp"
#include "plumb/poller/bus_poller.hpp"
#include "plumb/result.hpp"

namespace plumb::daemon {

using GpioLineOpener = std::function<drivers::DriverResult<std::unique_ptr<drivers::OutputLine>>(
    const drivers::GpioLineConfig&)>;

// drivers::open_gpio_line (libgpiod 1.6).
GpioLineOpener libgpiod_line_opener();

struct BusWiring {
  // Declared before the poller, so destroyed after it: the bus's direction hook and the
  // poller's power switch borrow these lines.
  std::vector<std::unique_ptr<drivers::OutputLine>> lines;
  std::unique_ptr<poller::BusPoller> poller;  // not started
  std::string description;                    // one line for the start-up log
};

// The whole-transaction deadline of a bus's polls: for a serial bus the reply and byte
// timeouts plus the longest frame time at its baud rate; for a CAN bus the wait for a frame,
// plus (CANopen) the SDO set-up of a node (0x6000, 0x1800 sub 2 and sub 5).
std::int64_t transaction_deadline_ms(const config::Config& cfg, const config::Bus& bus);

// Creates the bus, adds its sensors, opens its GPIO lines and makes the (stopped) poller.
// Errors name the bus (and the GPIO chip and line): an unknown driver option, a missing
// gpiochip, a busy line.
// clock and output_ready go to the poller (poller::PollerOptions); null: the real clock and
// no output notification.
Result<BusWiring> wire_bus(const config::Config& cfg, const config::Bus& bus,
                           const GpioLineOpener& open_line, Clock* clock = nullptr,
                           Wakeup* output_ready = nullptr);

}  // namespace plumb::daemon
