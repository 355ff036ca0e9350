// SPDX-License-Identifier: Apache-2.0
// The after-failure rule every bus kind shares (private to drivers/src): the first good
// reading after a failing streak is marked kQualityRecovered (docs/devices.md "Quality bits").
#pragma once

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

}  // namespace plumb::drivers::detail
