// SPDX-License-Identifier: Apache-2.0
// Internal to the Modbus RTU bus (modbus_bus.cpp): reading one reply with an overall bound,
// and libmodbus's errno as a DriverError (modbus_rtu_io.cpp).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "bus_common.hpp"
#include "plumb/drivers/driver.hpp"

namespace plumb::drivers::detail {

// Reads one RTU reply to a read of `count` registers with `function`, bounded as a whole:
// the first byte within the response timeout, each further byte within the byte timeout of
// the one before (Modbus over Serial Line v1.02 §2.5.1.1: gaps < 1.5 characters; the
// timeouts are the configured, more generous ones), and everything before `deadline`.
// libmodbus's own receive (3.1.6 _modbus_receive_msg) restarts the byte timeout on every
// byte with no overall bound, so a slave dribbling its reply byte by byte held a 60 ms
// transaction for 183-288 ms; this loop cannot overrun the deadline by more than a wake-up.
// The frame is 5 + 2N bytes, or 5 for an exception (function | 0x80, MB App Protocol §7).
struct ReplyRead {
  std::vector<std::uint8_t> frame;
  bool complete = false;
  bool deadline_hit = false;  // stopped by the deadline rather than a timeout
  int error = 0;              // errno of a failed read (the port went away)
};

ReplyRead read_reply(int fd, std::uint8_t function, std::uint16_t count, Nanos response_timeout,
                     Nanos byte_timeout, MonoTime deadline);

// Maps libmodbus's errno after a failed read (modbus.h: EMBX* exceptions, EMB* errors).
DriverError map_errno(int e, const std::string& who);

}  // namespace plumb::drivers::detail
