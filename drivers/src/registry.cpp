// SPDX-License-Identifier: Apache-2.0
// The driver table (chrony-style refclock table): protocol name -> transport -> factory.
// make_bus and make_can_bus validate the options of their transport and then dispatch here.
#include "plumb/drivers/registry.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>

#include "factories.hpp"
#include "plumb/drivers/can_bus.hpp"
#include "plumb/drivers/presets.hpp"
#include "plumb/drivers/serial_port.hpp"

namespace plumb::drivers {
namespace {

using SerialFactory = std::unique_ptr<Bus> (*)(const BusOptions&);
using CanFactory = std::unique_ptr<Bus> (*)(const CanBusOptions&, CanChannel);

struct Entry {
  ProtocolInfo info;
  SerialFactory serial = nullptr;  // set for Transport::serial
  CanFactory can = nullptr;        // set for Transport::can
};

// docs/devices.md §1-5: Modbus RTU and the BCD frames on RS-485, CANopen CiA 410 and J1939
// on CAN.
const Entry kTable[] = {
    {{kProtocolModbus, Transport::serial}, detail::make_modbus_bus, nullptr},
    {{kProtocolBcd, Transport::serial}, detail::make_bcd_bus, nullptr},
    {{kProtocolCanopen, Transport::can}, nullptr, detail::make_canopen_bus},
    {{kProtocolJ1939, Transport::can}, nullptr, detail::make_j1939_bus},
};

const Entry* find_entry(std::string_view name, Transport transport) {
  for (const Entry& e : kTable)
    if (e.info.name == name && e.info.transport == transport) return &e;
  return nullptr;
}

}  // namespace

std::span<const ProtocolInfo> protocols() noexcept {
  static const auto kInfos = [] {
    std::array<ProtocolInfo, std::size(kTable)> a{};
    std::transform(std::begin(kTable), std::end(kTable), a.begin(),
                   [](const Entry& e) { return e.info; });
    return a;
  }();
  return kInfos;
}

std::span<const std::string_view> all_protocol_names() noexcept {
  static const auto kNames = [] {
    std::array<std::string_view, std::size(kTable)> a{};
    std::transform(std::begin(kTable), std::end(kTable), a.begin(),
                   [](const Entry& e) { return e.info.name; });
    return a;
  }();
  return kNames;
}

const ProtocolInfo* find_protocol(std::string_view name) noexcept {
  for (const Entry& e : kTable)
    if (e.info.name == name) return &e.info;
  return nullptr;
}

bool is_can_protocol(std::string_view name) noexcept {
  const ProtocolInfo* p = find_protocol(name);
  return p != nullptr && p->transport == Transport::can;
}

std::string protocol_names(Transport transport) {
  std::string out;
  for (const Entry& e : kTable) {
    if (e.info.transport != transport) continue;
    if (!out.empty()) out += ", ";
    out += e.info.name;
  }
  return out;
}

DriverResult<std::unique_ptr<Bus>> make_bus(const BusOptions& options) {
  if (auto c = check_serial(options.serial); !c) return unexpected(c.error());
  if (options.response_timeout_ms <= 0 || options.byte_timeout_ms <= 0 ||
      options.inter_request_pause_ms < 0)
    return driver_fail(DriverErrc::invalid_config, "timeouts must be > 0 ms and the pause >= 0 ms");
  if (const Entry* e = find_entry(options.protocol, Transport::serial)) return e->serial(options);
  return driver_fail(DriverErrc::invalid_config,
                     fmt::format("unknown bus protocol '{}'; valid: {}", options.protocol,
                                 protocol_names(Transport::serial)));
}

DriverResult<std::unique_ptr<Bus>> make_can_bus(const CanBusOptions& options, CanChannel channel) {
  if (options.sdo_timeout_ms <= 0 || options.heartbeat_timeout_ms < 0 ||
      (options.trigger == TpdoTrigger::event_timer &&
       (options.event_timer_ms <= 0 || options.event_timer_ms > 0xFFFF)))
    return driver_fail(DriverErrc::invalid_config,
                       "CAN bus: sdo_timeout_ms must be > 0, heartbeat_timeout_ms >= 0, "
                       "event_timer_ms in 1..65535 (0x1800 sub 5 is a u16)");
  if (const Entry* e = find_entry(options.protocol, Transport::can))
    return e->can(options, std::move(channel));
  return driver_fail(DriverErrc::invalid_config,
                     fmt::format("unknown CAN protocol '{}'; valid: {}", options.protocol,
                                 protocol_names(Transport::can)));
}

DriverResult<std::string> can_protocol_of(std::string_view driver) {
  if (driver == kDriverCia410) return std::string(kProtocolCanopen);
  if (driver == kDriverJ1939Ssi || driver == kDriverJ1939Ssi2) return std::string(kProtocolJ1939);
  return driver_fail(DriverErrc::invalid_config,
                     fmt::format("unknown CAN driver '{}'; valid: {}, {}, {}", driver,
                                 kDriverCia410, kDriverJ1939Ssi, kDriverJ1939Ssi2));
}

}  // namespace plumb::drivers
