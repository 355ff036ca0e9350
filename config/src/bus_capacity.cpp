// SPDX-License-Identifier: Apache-2.0
// The bus-capacity estimate of the configuration check (config.hpp, estimated_transaction_ms):
// the drivers' frame timing with the bus's assumed device turnaround.
#include "plumb/config/config.hpp"
#include "plumb/drivers/frame_timing.hpp"

namespace plumb::config {

double estimated_transaction_ms(const Bus& bus) {
  return drivers::estimated_transaction_ms(bus.protocol, bus.options.serial, bus.turnaround_ms,
                                           bus.options.inter_request_pause_ms);
}

}  // namespace plumb::config
