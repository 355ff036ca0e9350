// SPDX-License-Identifier: Apache-2.0
// plumbd's control socket across reloads (daemon/src/daemon_process.cpp): the server started
// from the configuration's [socket] (--socket PATH overriding its path for the whole run),
// and moved when a reload changes socket.path. Internal to plumb::daemon.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "plumb/config/config.hpp"
#include "plumb/daemon/runtime.hpp"
#include "plumb/daemon/socket_server.hpp"

namespace plumb::daemon {

// The socket settings of a configuration; path_override (when not empty) replaces its path.
SocketServerOptions socket_options(const config::Config& cfg, const std::string& path_override);

class SocketHost {
 public:
  // started_utc_ns: when the daemon started, for every server this host makes.
  SocketHost(Runtime& runtime, std::string path_override, std::int64_t started_utc_ns);
  // Starts the server; on failure polling and logging go on without the socket (plumbctl
  // says the daemon is unreachable).
  void start();
  // After an applied reload: a changed socket.path is bound first and only then the old one
  // closed, so a path that cannot be bound leaves the daemon reachable where it was. Clients
  // of the old socket are disconnected. Other [socket] changes apply at restart.
  void follow_reload();
  // The server, or null without a socket.
  [[nodiscard]] SocketServer* server() const noexcept { return server_.get(); }
  // Closes the server: no client is answered from a stopping runtime.
  void close() noexcept { server_.reset(); }

 private:
  Runtime& runtime_;
  std::string path_override_;
  std::int64_t started_utc_ns_;
  SocketServerOptions options_;
  std::unique_ptr<SocketServer> server_;
};

}  // namespace plumb::daemon
