// SPDX-License-Identifier: Apache-2.0
// direction_hook: an OutputLine as the RS-485 DE/RE hook of BusOptions::direction (gpio.hpp).
#include <spdlog/spdlog.h>

#include "plumb/drivers/gpio.hpp"

namespace plumb::drivers {

std::function<void(bool)> direction_hook(OutputLine& line,
                                         std::shared_ptr<std::atomic<long>> failures) {
  if (!failures) failures = std::make_shared<std::atomic<long>>(0);
  return [&line, failures](bool transmit) {
    if (auto s = line.set(transmit); !s && failures->fetch_add(1) == 0) {
      spdlog::error("RS-485 direction line {}: {} (further failures are counted, not logged)",
                    line.name(), s.error().message);
    }
  };
}

}  // namespace plumb::drivers
