// SPDX-License-Identifier: Apache-2.0
// Internal to plumbd: waiting for the storage writer's answer to a change (a future the
// writer fulfils when the change is committed or refused), without outliving a stopping
// daemon: a socket request waits at most its storage_wait (request_handler.hpp); the
// background reprocessing waits as long as the writer takes.
#pragma once

#include <atomic>
#include <chrono>
#include <future>
#include <optional>

#include "request_handler.hpp"

namespace plumb::daemon {

// Waits in 50 ms slices, so that a stopping daemon does not wait out the whole bound.
// False: no answer (stopping, past the deadline when there is one, or no future at all).
template <class T>
bool wait_writer_until(std::future<T>& f,
                       std::optional<std::chrono::steady_clock::time_point> deadline,
                       const std::atomic<bool>& stopping) {
  if (!f.valid()) return false;
  while (f.wait_for(std::chrono::milliseconds(50)) != std::future_status::ready) {
    if (stopping.load() || (deadline && std::chrono::steady_clock::now() >= *deadline))
      return false;
  }
  return true;
}

// A socket request's wait: bounded by its storage_wait.
template <class T>
bool wait_writer(std::future<T>& f, const SlowRequest& q, const std::atomic<bool>& stopping) {
  return wait_writer_until(f, std::chrono::steady_clock::now() + q.storage_wait, stopping);
}

}  // namespace plumb::daemon
