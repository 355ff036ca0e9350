// SPDX-License-Identifier: Apache-2.0
// A bounded multi-producer queue whose producers never wait: a full queue rejects and counts.
//
// The bus thread pushes readings and events; the consumer (storage writer, daemon) drains
// them. A slow consumer therefore costs data, never bus time: try_push() takes the lock only
// for an O(1) ring-buffer insert and returns false when full, and dropped() counts every
// rejected item so that the loss is reported.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <mutex>
#include <optional>
#include <utility>
#include <vector>

namespace plumb::poller {

template <class T>
class BoundedQueue {
 public:
  explicit BoundedQueue(std::size_t capacity) : ring_(capacity > 0 ? capacity : 1) {}
  BoundedQueue(const BoundedQueue&) = delete;
  BoundedQueue& operator=(const BoundedQueue&) = delete;

  // Never blocks on the consumer. false (and dropped() + 1) when full.
  bool try_push(T item) {
    {
      std::lock_guard lock(mu_);
      if (size_ == ring_.size()) {
        ++dropped_;
        return false;
      }
      ring_[(head_ + size_) % ring_.size()] = std::move(item);
      ++size_;
      ++pushed_;
    }
    cv_.notify_one();
    return true;
  }

  std::optional<T> try_pop() {
    std::lock_guard lock(mu_);
    return pop_locked();
  }

  // Waits up to `timeout` for an item.
  template <class Rep, class Period>
  std::optional<T> pop_for(std::chrono::duration<Rep, Period> timeout) {
    std::unique_lock lock(mu_);
    cv_.wait_for(lock, timeout, [this] { return size_ > 0; });
    return pop_locked();
  }

  // Moves up to `max` items into `out`; returns how many.
  std::size_t drain(std::vector<T>& out, std::size_t max = SIZE_MAX) {
    std::lock_guard lock(mu_);
    std::size_t n = 0;
    while (n < max && size_ > 0) {
      out.push_back(std::move(*pop_locked()));
      ++n;
    }
    return n;
  }

  [[nodiscard]] std::size_t capacity() const noexcept { return ring_.size(); }
  [[nodiscard]] std::size_t size() const {
    std::lock_guard lock(mu_);
    return size_;
  }
  [[nodiscard]] std::uint64_t dropped() const {
    std::lock_guard lock(mu_);
    return dropped_;
  }
  [[nodiscard]] std::uint64_t pushed() const {
    std::lock_guard lock(mu_);
    return pushed_;
  }

 private:
  std::optional<T> pop_locked() {
    if (size_ == 0) return std::nullopt;
    std::optional<T> item(std::move(ring_[head_]));
    head_ = (head_ + 1) % ring_.size();
    --size_;
    return item;
  }

  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::vector<T> ring_;
  std::size_t head_ = 0;
  std::size_t size_ = 0;
  std::uint64_t dropped_ = 0;
  std::uint64_t pushed_ = 0;
};

}  // namespace plumb::poller
