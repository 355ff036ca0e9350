// SPDX-License-Identifier: Apache-2.0
// The timeout argument of poll(2) for a deadline (private to drivers/src), shared by the
// serial port and the CAN channel.
#pragma once

#include "plumb/time.hpp"

namespace plumb::drivers::detail {

// The milliseconds left until `deadline` (CLOCK_MONOTONIC), rounded up so that a wait does
// not end before it; 0 once it has passed.
inline int poll_timeout_ms(MonoTime deadline) {
  const Nanos left = deadline - mono_now();
  if (left <= Nanos(0)) return 0;
  return static_cast<int>(ceil_ms(left));
}

}  // namespace plumb::drivers::detail
