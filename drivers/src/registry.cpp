// SPDX-License-Identifier: Apache-2.0
// make_bus: the driver table, selected by protocol name (chrony-style refclock table).
#include <fmt/format.h>

#include "plumb/drivers/presets.hpp"
#include "plumb/drivers/serial_port.hpp"

namespace plumb::drivers {

std::unique_ptr<Bus> make_modbus_bus(const BusOptions& options);
std::unique_ptr<Bus> make_bcd_bus(const BusOptions& options);

DriverResult<std::unique_ptr<Bus>> make_bus(const BusOptions& options) {
  if (auto c = check_serial(options.serial); !c) return unexpected(c.error());
  if (options.response_timeout_ms <= 0 || options.byte_timeout_ms <= 0 ||
      options.inter_request_pause_ms < 0)
    return driver_fail(DriverErrc::invalid_config, "timeouts must be > 0 ms and the pause >= 0 ms");
  if (options.protocol == kProtocolModbus) return make_modbus_bus(options);
  if (options.protocol == kProtocolBcd) return make_bcd_bus(options);
  return driver_fail(DriverErrc::invalid_config,
                     fmt::format("unknown bus protocol '{}'; valid: {}, {}", options.protocol,
                                 kProtocolBcd, kProtocolModbus));
}

}  // namespace plumb::drivers
