// SPDX-License-Identifier: Apache-2.0
// The one table of bus protocols (drivers/src/registry.cpp): each protocol's name, its
// transport (a serial line or a CAN interface) and its factory. make_bus (driver.hpp) and
// make_can_bus (can_bus.hpp) both look a protocol up here, so a new driver family is one row
// of that table, and an unknown protocol's error lists the valid ones of its transport.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>

namespace plumb::drivers {

enum class Transport : std::uint8_t { serial, can };

struct ProtocolInfo {
  std::string_view name;  // the `protocol` of a [[bus]] (docs/devices.md)
  Transport transport;
};

// Every bus protocol, in the table's order (serial ones first).
std::span<const ProtocolInfo> protocols() noexcept;
// The names of every bus protocol, in the table's order (the `protocol` choices of a
// [[bus]], config/src/bus_reader.cpp).
std::span<const std::string_view> all_protocol_names() noexcept;
// The protocol of that name, or nullptr.
const ProtocolInfo* find_protocol(std::string_view name) noexcept;
// True for a protocol that runs on a CAN interface rather than a serial line.
bool is_can_protocol(std::string_view name) noexcept;
// "a, b, c": the names of the protocols of one transport, for error messages.
std::string protocol_names(Transport transport);

}  // namespace plumb::drivers
