// SPDX-License-Identifier: Apache-2.0
// plumbd's control socket across reloads (socket_host.hpp).
#include "socket_host.hpp"

#include <spdlog/spdlog.h>

#include <utility>

#include "plumb/time.hpp"

namespace plumb::daemon {

SocketServerOptions socket_options(const config::Config& cfg, const std::string& path_override) {
  SocketServerOptions so;
  so.path = path_override.empty() ? cfg.socket.path : path_override;
  so.mode = cfg.socket.mode;
  so.read_group = cfg.socket.read_group;
  so.admin_group = cfg.socket.admin_group;
  so.max_clients = static_cast<std::size_t>(cfg.socket.max_clients);
  so.reserved_admin_clients = static_cast<std::size_t>(cfg.socket.reserved_admin_clients);
  so.max_clients_per_uid = static_cast<std::size_t>(cfg.socket.max_clients_per_uid);
  so.idle_timeout = std::chrono::seconds(cfg.socket.idle_timeout_s);
  return so;
}

SocketHost::SocketHost(Runtime& runtime, std::string path_override, std::int64_t started_utc_ns)
    : runtime_(runtime),
      path_override_(std::move(path_override)),
      started_utc_ns_(started_utc_ns) {}

void SocketHost::start() {
  options_ = socket_options(runtime_.config(), path_override_);
  options_.started_utc_ns = started_utc_ns_;
  if (auto started = SocketServer::start(runtime_, options_)) {
    server_ = std::move(*started);
  } else {
    spdlog::error("socket: {}; plumbctl cannot reach this daemon", started.error().message);
  }
}

void SocketHost::follow_reload() {
  auto next = socket_options(runtime_.config(), path_override_);
  next.started_utc_ns = started_utc_ns_;
  const SocketServerOptions& so = options_;
  if (next.path == so.path && server_) {
    if (next.mode != so.mode || next.read_group != so.read_group ||
        next.max_clients != so.max_clients ||
        next.reserved_admin_clients != so.reserved_admin_clients ||
        next.max_clients_per_uid != so.max_clients_per_uid ||
        next.idle_timeout != so.idle_timeout) {
      spdlog::warn(
          "socket {}: mode, read group and connection limit changes apply when the "
          "socket path changes or at restart",
          so.path);
    }
    server_->refresh_groups();
    return;
  }
  auto started = SocketServer::start(runtime_, next);
  if (!started) {
    spdlog::error("socket: cannot move to {} ({}); staying on {}", next.path,
                  started.error().message, server_ ? so.path : std::string("no socket"));
    if (server_) server_->refresh_groups();
    return;
  }
  spdlog::info("socket: moved from {} to {}", server_ ? so.path : std::string("no socket"),
               next.path);
  server_ = std::move(*started);  // the old server closes its clients and removes its file
  options_ = next;
}

}  // namespace plumb::daemon
