// SPDX-License-Identifier: Apache-2.0
// One socket client's I/O: non-blocking reads a chunk at a time, splitting them into request
// lines, writes with back-pressure, epoll interest, idle clients and closing
// (socket_server.hpp).
#include <fcntl.h>
#include <fmt/format.h>
#include <malloc.h>
#include <spdlog/spdlog.h>
#include <sys/epoll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "plumb/daemon/runtime.hpp"
#include "plumb/daemon/socket_server.hpp"
#include "plumb/protocol/protocol.hpp"
#include "plumb/time.hpp"
#include "socket_client.hpp"

namespace plumb::daemon {

using namespace socket_detail;

void SocketServer::queue(Client& c, std::string_view text) {
  c.out += text;
  queued_bytes_ += text.size();
}

void SocketServer::resume_blocked_clients() {
  blocked_by_total_ = false;
  std::vector<int> keys;
  keys.reserve(clients_.size());
  for (const auto& [fd, c] : clients_) keys.push_back(fd);
  for (int k : keys) {
    if (blocked_by_total_) return;  // the total filled up again: the rest wait their turn
    if (auto it = clients_.find(k); it != clients_.end()) process_lines(*it->second);
  }
}

void SocketServer::close_idle_clients(MonoTime now) {
  std::vector<int> idle;
  for (const auto& [fd, c] : clients_) {
    if (c->watching || c->in_flight) continue;
    if (now - c->last_io > opt_.idle_timeout) idle.push_back(fd);
  }
  for (int k : idle) {
    if (auto it = clients_.find(k); it != clients_.end()) {
      spdlog::info("socket: client {} idle for {} s ({} reply bytes unread); closed",
                   it->second->peer.describe(),
                   std::chrono::duration_cast<std::chrono::seconds>(opt_.idle_timeout).count(),
                   it->second->pending());
      close_client(k);
    }
  }
}

void SocketServer::give_memory_back() {
  if (!trim_wanted_) return;
  const MonoTime t = mono_now();
  if (t - last_trim_ < kTrimPeriod) return;
  trim_wanted_ = false;
  last_trim_ = t;
  ::malloc_trim(0);
}

// Reads a chunk at a time and answers what it holds before reading more: a client whose
// replies are queued (or whose request is with a worker) is not read from, so the input
// held for it stays at about one chunk plus one partial request (issue 17: a client that
// pipelines without reading cost megabytes).
void SocketServer::on_readable(Client& c) {
  const int key = c.fd.get();
  const std::uint64_t serial = c.serial;
  std::size_t total = 0;
  char buf[kReadChunkBytes];
  while (total < kReadPerServiceBytes) {
    const ssize_t r = ::recv(key, buf, sizeof buf, MSG_DONTWAIT);
    if (r == 0) {
      c.read_closed = true;
      // A last request without its newline still counts: the peer can send no more.
      if (!c.in.empty() && c.in.back() != '\n' && !c.discarding) c.in += '\n';
      break;
    }
    if (r < 0) {
      if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) break;
      close_client(key);
      return;
    }
    total += static_cast<std::size_t>(r);
    c.last_io = mono_now();
    c.in.append(buf, static_cast<std::size_t>(r));
    // Oversize without a newline: refuse now and skip to the next newline, so the buffer
    // never holds more than one request's worth.
    if (c.in.find('\n') == std::string::npos && c.in.size() > protocol::kMaxRequestBytes) {
      if (!c.discarding) {
        queue(c, protocol::error_reply(
                     "null", protocol::ErrorCode::request_too_large,
                     fmt::format("request longer than {} bytes", protocol::kMaxRequestBytes)));
        c.discarding = true;
      }
      c.in.clear();
    }
    if (c.in.find('\n') == std::string::npos) continue;  // no whole request yet
    process_lines(c);
    const auto it = clients_.find(key);
    if (it == clients_.end() || it->second->serial != serial) return;  // closed meanwhile
    if (c.in.find('\n') != std::string::npos) return;  // requests wait: read no more now
  }
  process_lines(c);
}

void SocketServer::process_lines(Client& c) {
  // Answer, send, and answer more while the client takes its replies as fast as they come:
  // a client is not read from while it has whole requests waiting, so they must not be
  // left waiting with nothing queued (no EPOLLOUT would come to resume them).
  const int key = c.fd.get();
  const std::uint64_t serial = c.serial;
  for (;;) {
    answer_lines(c);
    const auto it = clients_.find(key);
    if (it == clients_.end() || it->second->serial != serial) return;  // closed by flush
    if (c.in_flight || c.pending() >= opt_.client_reply_hold_bytes ||
        (queued_bytes_ >= opt_.max_queued_bytes_total && c.pending() > 0) ||
        c.in.find('\n') == std::string::npos) {
      return;
    }
  }
}

void SocketServer::flush(Client& c) {
  const int key = c.fd.get();
  while (c.pending() > 0) {
    const ssize_t w =
        ::send(key, c.out.data() + c.out_offset, c.pending(), MSG_NOSIGNAL | MSG_DONTWAIT);
    if (w < 0) {
      if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) break;
      close_client(key);
      return;
    }
    c.out_offset += static_cast<std::size_t>(w);
    queued_bytes_ -= static_cast<std::size_t>(w);
    c.last_io = mono_now();
  }
  if (c.pending() == 0) {
    c.out.clear();
    c.out_offset = 0;
    release_if_large(c.out, trim_wanted_);
    if (c.close_after_flush) {
      close_client(key);
      return;
    }
  } else if (c.out_offset > kKeepBufferBytes) {
    c.out.erase(0, c.out_offset);
    c.out_offset = 0;
  }
  if (c.pending() > opt_.max_output_bytes) {
    spdlog::warn("socket: client {} does not read its replies ({} bytes queued); disconnected",
                 c.peer.describe(), c.pending());
    close_client(key);
    return;
  }
  update_interest(c);
}

void SocketServer::update_interest(Client& c) {
  std::uint32_t want = 0;
  // Back-pressure: a client with replies queued beyond the hold, or with requests not yet
  // answered (a worker has one of its requests, or the total is full), is not read from
  // until they are; the kernel's socket buffer then stops the sender.
  if (!c.read_closed && c.pending() < opt_.client_reply_hold_bytes && !c.in_flight &&
      c.in.find('\n') == std::string::npos) {
    want |= EPOLLIN;
  }
  if (c.pending() > 0) want |= EPOLLOUT;
  if (want == c.events) return;
  epoll_event ev{};
  ev.events = want;
  ev.data.fd = c.fd.get();
  if (::epoll_ctl(epoll_.get(), EPOLL_CTL_MOD, c.fd.get(), &ev) == 0) c.events = want;
}

void SocketServer::close_client(int fd) {
  const auto it = clients_.find(fd);
  if (it == clients_.end()) return;
  ::epoll_ctl(epoll_.get(), EPOLL_CTL_DEL, fd, nullptr);
  it->second->gone->store(true);  // a queued read of this client is skipped
  queued_bytes_ -= it->second->pending();
  if (it->second->out.capacity() >= kKeepBufferBytes ||
      it->second->in.capacity() >= kKeepBufferBytes) {
    trim_wanted_ = true;
  }
  if (it->second->watch_dropped > 0) {
    spdlog::info("socket: watcher {} left; {} readings were dropped while it lagged",
                 it->second->peer.describe(), it->second->watch_dropped);
  }
  clients_.erase(it);  // closes the fd
}

}  // namespace plumb::daemon
