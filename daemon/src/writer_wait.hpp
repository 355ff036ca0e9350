// SPDX-License-Identifier: Apache-2.0
// Internal to plumbd's worker side: waiting for the storage writer's answer to a change
// request, bounded by the request's storage_wait (request_handler.hpp).
#pragma once

#include <atomic>
#include <chrono>
#include <future>

#include "request_handler.hpp"

namespace plumb::daemon {

// Waits for a writer answer in 50 ms slices, so that a stopping daemon does not wait out the
// whole storage_wait. False: no answer (stopping, past storage_wait, or no command at all).
template <class T>
bool wait_writer(std::future<T>& f, const SlowRequest& q, const std::atomic<bool>& stopping) {
  if (!f.valid()) return false;
  const auto deadline = std::chrono::steady_clock::now() + q.storage_wait;
  while (f.wait_for(std::chrono::milliseconds(50)) != std::future_status::ready) {
    if (stopping.load() || std::chrono::steady_clock::now() >= deadline) return false;
  }
  return true;
}

}  // namespace plumb::daemon
