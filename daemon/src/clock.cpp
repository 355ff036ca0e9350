// SPDX-License-Identifier: Apache-2.0
// Kernel clock synchronisation state through adjtimex(2) (see clock.hpp).
#include "plumb/daemon/clock.hpp"

#include <sys/timex.h>

namespace plumb::daemon {

bool utc_clock_unsynchronised() noexcept {
  timex tx{};
  tx.modes = 0;  // read only
  const int state = adjtimex(&tx);
  return state == TIME_ERROR || state < 0 || (tx.status & STA_UNSYNC) != 0;
}

}  // namespace plumb::daemon
