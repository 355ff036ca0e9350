// SPDX-License-Identifier: Apache-2.0
// plumbd's epoll main loop (event_loop.hpp).
#include "event_loop.hpp"

#include <sys/epoll.h>
#include <unistd.h>

#include <cerrno>
#include <utility>

namespace plumb::daemon {

EventLoop::EventLoop() : ep_(epoll_create1(EPOLL_CLOEXEC)) {}

EventLoop::~EventLoop() {
  if (ep_ >= 0) close(ep_);
}

bool EventLoop::add(int fd, std::function<void()> on_ready) {
  epoll_event ev{};
  ev.events = EPOLLIN;
  ev.data.fd = fd;
  if (epoll_ctl(ep_, EPOLL_CTL_ADD, fd, &ev) != 0) return false;
  handlers_[fd] = std::move(on_ready);
  return true;
}

void EventLoop::remove(int fd) {
  if (handlers_.erase(fd) > 0) (void)epoll_ctl(ep_, EPOLL_CTL_DEL, fd, nullptr);
}

int EventLoop::run_once(int timeout_ms) {
  epoll_event evs[8];
  const int n = epoll_wait(ep_, evs, 8, timeout_ms);
  if (n < 0) return errno == EINTR ? 0 : -1;
  for (int i = 0; i < n; ++i) {
    // A handler may have removed a later fd (a socket moved by a reload): look it up.
    if (auto it = handlers_.find(evs[i].data.fd); it != handlers_.end()) {
      auto handler = it->second;  // a handler may remove itself
      handler();
    }
  }
  return n;
}

}  // namespace plumb::daemon
