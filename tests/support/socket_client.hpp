// SPDX-License-Identifier: Apache-2.0
// Test helper: one request to a running plumbd over its Unix socket (docs/protocol.md).
#pragma once

#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

namespace plumb::testing {

// Sends {"method": method, "params": params} and returns the reply object, or nullopt when
// the daemon cannot be reached or does not answer within the timeout.
inline std::optional<nlohmann::json> request(
    const std::string& socket_path, const std::string& method,
    const nlohmann::json& params = nlohmann::json::object(),
    std::chrono::milliseconds timeout = std::chrono::seconds(10)) {
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return std::nullopt;
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  if (socket_path.size() >= sizeof addr.sun_path) {
    ::close(fd);
    return std::nullopt;
  }
  std::memcpy(addr.sun_path, socket_path.c_str(), socket_path.size() + 1);
  if (::connect(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
    ::close(fd);
    return std::nullopt;
  }
  const std::string line =
      nlohmann::json{{"v", 1}, {"id", 1}, {"method", method}, {"params", params}}.dump() + "\n";
  if (::send(fd, line.data(), line.size(), MSG_NOSIGNAL) != static_cast<ssize_t>(line.size())) {
    ::close(fd);
    return std::nullopt;
  }
  std::string reply;
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (reply.find('\n') == std::string::npos) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        end - std::chrono::steady_clock::now());
    if (left.count() <= 0) break;
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(left.count())) <= 0) break;
    char buf[65536];
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n <= 0) break;
    reply.append(buf, static_cast<std::size_t>(n));
  }
  ::close(fd);
  const auto nl = reply.find('\n');
  if (nl == std::string::npos) return std::nullopt;
  auto j = nlohmann::json::parse(reply.substr(0, nl), nullptr, false);
  if (j.is_discarded()) return std::nullopt;
  return j;
}

}  // namespace plumb::testing
