// SPDX-License-Identifier: Apache-2.0
// plumbd's main loop (daemon/src/daemon_process.cpp): one epoll set, each source an fd with
// its handler; the thread sleeps until one is ready (no periodic wake-up unless a timer is
// added: the watchdog's). To add a source (say a CLOCK_REALTIME timerfd with
// TFD_TIMER_CANCEL_ON_SET for clock steps), open the fd and call loop.add(fd, handler) before
// the loop runs; the handler reads its fd (epoll is level-triggered) and may set flags that
// the loop body acts on after run_once(). Internal to plumb::daemon.
#pragma once

#include <functional>
#include <map>

namespace plumb::daemon {

class EventLoop {
 public:
  EventLoop();
  ~EventLoop();
  EventLoop(const EventLoop&) = delete;
  EventLoop& operator=(const EventLoop&) = delete;
  [[nodiscard]] bool ok() const noexcept { return ep_ >= 0; }

  bool add(int fd, std::function<void()> on_ready);
  void remove(int fd);
  // Waits up to timeout_ms (-1: until a source is ready), then runs the ready handlers.
  // Returns the number of ready sources (0: timed out).
  int run_once(int timeout_ms);

 private:
  int ep_;
  std::map<int, std::function<void()>> handlers_;
};

}  // namespace plumb::daemon
