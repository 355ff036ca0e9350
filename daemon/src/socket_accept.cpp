// SPDX-License-Identifier: Apache-2.0
// Accepting socket clients: peer credentials, the connection limits (per daemon, per uid and
// the places kept for root and the admin group), and the events of refused requests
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

#include "plumb/daemon/peer_auth.hpp"
#include "plumb/daemon/runtime.hpp"
#include "plumb/daemon/socket_server.hpp"
#include "plumb/protocol/protocol.hpp"
#include "plumb/time.hpp"
#include "socket_client.hpp"

namespace plumb::daemon {

using namespace socket_detail;

std::string SocketServer::refusal_for(const PeerCredentials& peer, PeerAccess access) const {
  const std::size_t n = clients_.size();
  if (n >= opt_.max_clients) {
    return fmt::format("{} clients connected already; try again later", opt_.max_clients);
  }
  const bool privileged = peer.uid == 0 || access == PeerAccess::change;
  const std::size_t reserved = std::min(opt_.reserved_admin_clients, opt_.max_clients);
  if (!privileged && n >= opt_.max_clients - reserved) {
    return fmt::format(
        "{} clients connected already (the other {} are kept for root and '{}'); "
        "try again later",
        n, reserved, opt_.admin_group);
  }
  if (peer.uid != 0) {
    const auto same = static_cast<std::size_t>(
        std::count_if(clients_.begin(), clients_.end(),
                      [&](const auto& kv) { return kv.second->peer.uid == peer.uid; }));
    if (same >= opt_.max_clients_per_uid) {
      return fmt::format(
          "uid {} has {} connections already (socket.max_clients_per_uid); "
          "close one first",
          peer.uid, same);
    }
  }
  return {};
}

void SocketServer::accept_clients() {
  for (;;) {
    UniqueFd fd(::accept4(listen_.get(), nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC));
    if (!fd.valid()) {
      if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) {
        spdlog::warn("socket accept: {}", std::strerror(errno));
      }
      return;
    }
    auto peer = peer_credentials(fd.get());
    if (!peer) {
      spdlog::warn("socket: {}; connection refused", peer.error().message);
      continue;
    }
    const PeerAccess access = access_for(*peer, groups_);
    if (const std::string why = refusal_for(*peer, access); !why.empty()) {
      spdlog::warn("socket: client {} refused: {}", peer->describe(), why);
      const std::string line =
          protocol::error_reply("null", protocol::ErrorCode::too_many_clients, why);
      (void)!::send(fd.get(), line.data(), line.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
      continue;  // fd closes here
    }
    auto c = std::make_unique<Client>();
    c->peer = std::move(*peer);
    c->access = access;
    c->last_io = mono_now();
    c->fd = std::move(fd);
    const int key = c->fd.get();
    epoll_event ev{};
    ev.events = EPOLLIN;
    ev.data.fd = key;
    if (::epoll_ctl(epoll_.get(), EPOLL_CTL_ADD, key, &ev) != 0) {
      spdlog::warn("socket epoll_ctl: {}", std::strerror(errno));
      continue;
    }
    c->events = EPOLLIN;
    c->serial = ++next_serial_;
    spdlog::debug("socket: client {} connected", c->peer.describe());
    clients_.emplace(key, std::move(c));
  }
}

void SocketServer::note_denied(const PeerCredentials& peer, const std::string& method) {
  spdlog::warn("socket: {} refused to {}", method, peer.describe());
  const MonoTime t = mono_now();
  if (t - denial_window_ > std::chrono::minutes(1)) {
    denial_window_ = t;
    denials_in_window_ = 0;
  }
  if (++denials_in_window_ > kDenialEventsPerMinute) return;
  storage::Event e;
  e.time = now();
  e.kind = storage::EventKind::access_denied;
  e.detail = fmt::format("access denied: {} refused to {}", method, peer.describe());
  runtime_.writer().enqueue(std::move(e));
}

}  // namespace plumb::daemon
