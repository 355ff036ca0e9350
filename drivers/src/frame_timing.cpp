// SPDX-License-Identifier: Apache-2.0
// Serial frame timing (frame_timing.hpp).
#include "plumb/drivers/frame_timing.hpp"

#include "plumb/drivers/presets.hpp"

namespace plumb::drivers {

double character_ms(const SerialSettings& serial) noexcept {
  // Modbus over Serial Line v1.02 §2.5.1.1 (docs/devices.md §1): a character is start + data
  // + parity + stop bits.
  const int bits = 1 + serial.data_bits + (serial.parity == 'N' ? 0 : 1) + serial.stop_bits;
  return 1000.0 * bits / serial.baud;
}

double frame_silence_ms(const SerialSettings& serial) noexcept {
  // Frames are separated by >= 3.5 characters, fixed 1.75 ms above 19200 baud (docs/devices.md §1).
  return serial.baud > 19200 ? 1.75 : 3.5 * character_ms(serial);
}

double estimated_transaction_ms(std::string_view protocol, const SerialSettings& serial,
                                std::int64_t turnaround_ms,
                                std::int64_t inter_request_pause_ms) noexcept {
  // Frame sizes: Modbus read of 4 registers, request 8 bytes, reply 5 + 2*4 bytes
  // (docs/devices.md §1); BCD: request up to 8 bytes, reply up to 20 bytes (docs/devices.md §2).
  const bool modbus = protocol == kProtocolModbus;
  const double bytes = modbus ? 8.0 + 13.0 : 8.0 + 20.0;
  return bytes * character_ms(serial) + 2.0 * frame_silence_ms(serial) +
         static_cast<double>(turnaround_ms) + static_cast<double>(inter_request_pause_ms);
}

}  // namespace plumb::drivers
