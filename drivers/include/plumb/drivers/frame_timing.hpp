// SPDX-License-Identifier: Apache-2.0
// Serial frame timing: how long characters, inter-frame silences and one poll transaction
// last on a serial bus (Modbus over Serial Line v1.02 §2.5.1.1, docs/devices.md §1-2).
// The configuration check (config/src/bus_capacity.cpp) and the daemon's transaction
// deadline (daemon/src/bus_factory.cpp) estimate bus load from it.
#pragma once

#include <cstdint>
#include <string_view>

#include "plumb/drivers/driver.hpp"

namespace plumb::drivers {

// One character on the wire (start + data + parity + stop bits), in ms.
double character_ms(const SerialSettings& serial) noexcept;

// The silence that ends a frame: 3.5 characters, fixed at 1.75 ms above 19200 baud.
double frame_silence_ms(const SerialSettings& serial) noexcept;

// Estimated duration of one poll transaction on a serial bus of `protocol`: request and
// reply frames (Modbus: a read of 4 registers, 8 + 13 bytes; BCD: up to 8 + 20 bytes), two
// frame silences, the device turnaround and the pause kept after each transaction.
double estimated_transaction_ms(std::string_view protocol, const SerialSettings& serial,
                                std::int64_t turnaround_ms,
                                std::int64_t inter_request_pause_ms) noexcept;

}  // namespace plumb::drivers
