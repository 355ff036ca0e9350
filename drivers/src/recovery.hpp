// SPDX-License-Identifier: Apache-2.0
// The poll rule every bus kind shares (private to drivers/src): a bad index is a
// configuration error, and the first good reading after a failing streak is marked
// kQualityRecovered (docs/devices.md "Quality bits").
#pragma once

#include <fmt/format.h>

#include <cstddef>
#include <vector>

#include "plumb/drivers/driver.hpp"

namespace plumb::drivers::detail {

// Tracks a sensor's failing streak: the first good reading after failures is marked
// kQualityRecovered.
inline DriverResult<RawReading> note_recovery(bool& failing, DriverResult<RawReading> r) {
  if (!r) {
    failing = true;
    return r;
  }
  if (failing) r->quality |= kQualityRecovered;
  failing = false;
  return r;
}

// Bus::poll of every bus: checks the index, runs one transaction, `transaction(sensor)`, on
// that sensor (a struct with a `bool failing`) and passes its result through note_recovery.
template <typename Sensor, typename Transaction>
DriverResult<RawReading> poll_sensor(std::vector<Sensor>& sensors, std::size_t index,
                                     Transaction transaction) {
  if (index >= sensors.size())
    return driver_fail(DriverErrc::invalid_config, fmt::format("no sensor {}", index));
  Sensor& sensor = sensors[index];
  return note_recovery(sensor.failing, transaction(sensor));
}

}  // namespace plumb::drivers::detail
