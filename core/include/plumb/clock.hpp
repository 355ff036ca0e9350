// SPDX-License-Identifier: Apache-2.0
// The clock and the wake-up source of a scheduling thread, as one seam (issue 12, "Virtual
// time for the poller and the runtime").
//
// A thread that runs a schedule (a bus poller, the daemon's pipeline) needs two things from
// time: the current monotonic time, and a way to sleep until a deadline that another thread
// can cut short ("a reading is queued", "stop"). Both come from one Clock, so that a test can
// replace them together:
// - RealClock: CLOCK_MONOTONIC (docs/conventions.md §1) and a condition variable waited on
//   with std::chrono::steady_clock (CLOCK_MONOTONIC in libstdc++); no polling loop.
// - VirtualClock: time stands still until the test advances it. run_until() lets the threads
//   under test run until every one of them is blocked in wait_until(), then jumps to the
//   earliest deadline they wait for, and repeats: schedules of seconds or hours run in
//   microseconds, and the same way every time.
//
// A Wakeup is the wake-up source of one waiting thread: notify() makes that thread's current
// or next wait_until() return at once (a notification is remembered until it is consumed, so
// none is lost between a check and the wait).
#pragma once

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <limits>
#include <mutex>
#include <vector>

#include "plumb/time.hpp"

namespace plumb {

class VirtualClock;

class Wakeup {
 public:
  Wakeup() = default;
  Wakeup(const Wakeup&) = delete;
  Wakeup& operator=(const Wakeup&) = delete;

  // Wakes the thread waiting on this (or its next wait). Safe from any thread.
  inline void notify();

 private:
  friend class RealClock;
  friend class VirtualClock;
  std::mutex mu_;
  std::condition_variable cv_;
  bool pending_ = false;
  VirtualClock* waiting_on_ = nullptr;  // set while blocked in VirtualClock::wait_until
};

class Clock {
 public:
  static constexpr MonoTime kForever = MonoTime::max();
  virtual ~Clock() = default;
  // Monotonic time (CLOCK_MONOTONIC for the real clock).
  [[nodiscard]] virtual MonoTime now() const noexcept = 0;
  // Blocks until now() >= deadline or `wake` is notified; true when notified (the
  // notification is consumed), false when the deadline came.
  virtual bool wait_until(MonoTime deadline, Wakeup& wake) = 0;
  // A Timestamp whose mono_ns is this clock's time (utc_ns: the wall clock, or for a virtual
  // clock its fixed epoch plus the monotonic time).
  [[nodiscard]] virtual Timestamp stamp() const noexcept = 0;
};

class RealClock final : public Clock {
 public:
  [[nodiscard]] MonoTime now() const noexcept override { return mono_now(); }
  bool wait_until(MonoTime deadline, Wakeup& wake) override {
    std::unique_lock lock(wake.mu_);
    if (deadline == kForever) {
      wake.cv_.wait(lock, [&] { return wake.pending_; });
    } else {
      wake.cv_.wait_until(lock, deadline, [&] { return wake.pending_; });
    }
    const bool notified = wake.pending_;
    wake.pending_ = false;
    return notified;
  }
  [[nodiscard]] Timestamp stamp() const noexcept override { return plumb::now(); }
};

// The process-wide real clock (stateless; shared by every thread).
inline Clock& real_clock() {
  static RealClock clock;
  return clock;
}

class VirtualClock final : public Clock {
 public:
  explicit VirtualClock(MonoTime start = mono_time(1'000 * kNsPerS),
                        std::int64_t utc_epoch_ns = 1'750'000'000 * kNsPerS)
      : now_(start), utc_epoch_ns_(utc_epoch_ns) {}

  [[nodiscard]] MonoTime now() const noexcept override {
    std::lock_guard lock(mu_);
    return now_;
  }
  [[nodiscard]] Timestamp stamp() const noexcept override {
    Timestamp t;
    t.mono_ns = to_mono_ns(now());
    t.utc_ns = utc_epoch_ns_ + t.mono_ns;
    return t;
  }

  bool wait_until(MonoTime deadline, Wakeup& wake) override {
    std::unique_lock lock(wake.mu_);
    if (!wake.pending_ && deadline > now()) {
      {
        std::lock_guard g(mu_);
        waiters_.push_back({&wake, deadline});
        wake.waiting_on_ = this;
      }
      changed_.notify_all();
      wake.cv_.wait(lock, [&] { return wake.pending_ || now() >= deadline; });
      std::lock_guard g(mu_);
      remove_locked(&wake);
      wake.waiting_on_ = nullptr;
    }
    const bool notified = wake.pending_;
    wake.pending_ = false;
    return notified;
  }

  // Sets the time (never backwards) and wakes every waiter whose deadline has come.
  void advance_to(MonoTime t) {
    std::vector<Wakeup*> due;
    {
      std::lock_guard lock(mu_);
      now_ = std::max(now_, t);
      for (auto it = waiters_.begin(); it != waiters_.end();) {
        if (it->deadline <= now_) {
          due.push_back(it->wake);
          it = waiters_.erase(it);
        } else {
          ++it;
        }
      }
    }
    for (Wakeup* w : due) {
      std::lock_guard lock(w->mu_);
      w->cv_.notify_all();
    }
  }
  void advance_by(Nanos d) { advance_to(now() + d); }

  // Waits (in real time, at most real_timeout) until `threads` threads are blocked in
  // wait_until(); false when they are not (a thread busy or stuck: the test fails).
  bool wait_blocked(std::size_t threads,
                    std::chrono::milliseconds real_timeout = std::chrono::seconds(20)) {
    std::unique_lock lock(mu_);
    return changed_.wait_for(lock, real_timeout, [&] { return waiters_.size() >= threads; });
  }

  // Lets `threads` threads run until virtual time t_end: whenever all of them wait, time
  // jumps to the earliest deadline (or t_end). false if the threads did not settle.
  bool run_until(MonoTime t_end, std::size_t threads) {
    for (;;) {
      if (!wait_blocked(threads)) return false;
      const MonoTime next = next_deadline();
      if (next > t_end) {
        advance_to(t_end);
        return true;
      }
      advance_to(next);
    }
  }
  bool run_for(Nanos d, std::size_t threads) { return run_until(now() + d, threads); }

  // Threads blocked now, and the earliest deadline among them (kForever: none).
  [[nodiscard]] std::size_t blocked() const {
    std::lock_guard lock(mu_);
    return waiters_.size();
  }
  [[nodiscard]] MonoTime next_deadline() const {
    std::lock_guard lock(mu_);
    MonoTime next = kForever;
    for (const auto& w : waiters_) next = std::min(next, w.deadline);
    return next;
  }

 private:
  friend class Wakeup;
  struct Waiter {
    Wakeup* wake;
    MonoTime deadline;
  };
  void remove_locked(Wakeup* w) {
    waiters_.erase(std::remove_if(waiters_.begin(), waiters_.end(),
                                  [&](const Waiter& x) { return x.wake == w; }),
                   waiters_.end());
  }
  void released(Wakeup* w) {  // w notified: it no longer counts as blocked
    {
      std::lock_guard lock(mu_);
      remove_locked(w);
    }
    changed_.notify_all();
  }

  mutable std::mutex mu_;
  std::condition_variable changed_;
  MonoTime now_;
  std::int64_t utc_epoch_ns_;
  std::vector<Waiter> waiters_;
};

inline void Wakeup::notify() {
  std::lock_guard lock(mu_);
  pending_ = true;
  if (waiting_on_ != nullptr) waiting_on_->released(this);
  cv_.notify_all();
}

}  // namespace plumb
