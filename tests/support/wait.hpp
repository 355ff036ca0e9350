// SPDX-License-Identifier: Apache-2.0
// Test support: waiting for a condition (never a fixed sleep).
#pragma once

#include <chrono>
#include <thread>

namespace plumb::testing {

// Polls `done` every `every` until it holds or `bound` passes (a generous bound: the
// condition, not the bound, ends the wait). Returns whether it held; the last look is taken
// after the bound, so a condition that holds just in time counts.
template <class F>
bool eventually(F&& done, std::chrono::milliseconds bound = std::chrono::seconds(60),
                std::chrono::milliseconds every = std::chrono::milliseconds(100)) {
  const auto until = std::chrono::steady_clock::now() + bound;
  for (;;) {
    if (done()) return true;
    if (std::chrono::steady_clock::now() >= until) return done();
    std::this_thread::sleep_for(every);
  }
}

}  // namespace plumb::testing
