// SPDX-License-Identifier: Apache-2.0
// The bus factories of each driver family (private to drivers/src). Only registry.cpp calls
// them: it owns the one table of protocols (plumb/drivers/registry.hpp) and validates the
// options of a transport before it hands them on.
#pragma once

#include <memory>

#include "plumb/drivers/can_bus.hpp"
#include "plumb/drivers/driver.hpp"

namespace plumb::drivers::detail {

std::unique_ptr<Bus> make_modbus_bus(const BusOptions& options);
std::unique_ptr<Bus> make_bcd_bus(const BusOptions& options);
std::unique_ptr<Bus> make_canopen_bus(const CanBusOptions& options, CanChannel channel);
std::unique_ptr<Bus> make_j1939_bus(const CanBusOptions& options, CanChannel channel);

}  // namespace plumb::drivers::detail
