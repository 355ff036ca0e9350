// SPDX-License-Identifier: Apache-2.0
// The bus-capacity estimate of the configuration check (config.hpp, estimated_transaction_ms).
#include "plumb/config/config.hpp"

namespace plumb::config {

double estimated_transaction_ms(const Bus& bus, const Sensor& sensor) {
  // Modbus over Serial Line v1.02 §2.5.1.1: a character is start + data + parity + stop
  // bits; frames are separated by >= 3.5 characters (fixed 1.75 ms above 19200 baud).
  const auto& s = bus.options.serial;
  const int bits = 1 + s.data_bits + (s.parity == 'N' ? 0 : 1) + s.stop_bits;
  const double char_ms = 1000.0 * bits / s.baud;
  const double silence_ms = s.baud > 19200 ? 1.75 : 3.5 * char_ms;
  // Frame sizes: Modbus read of 4 registers, request 8 bytes, reply 5 + 2*4 bytes
  // (docs/devices.md §1); BCD: request up to 8 bytes, reply up to 20 bytes (docs/devices.md §2).
  const bool modbus = bus.protocol == "modbus-rtu";
  const double bytes = modbus ? 8.0 + 13.0 : 8.0 + 20.0;
  (void)sensor;
  return bytes * char_ms + 2.0 * silence_ms + static_cast<double>(bus.turnaround_ms) +
         static_cast<double>(bus.options.inter_request_pause_ms);
}

}  // namespace plumb::config
