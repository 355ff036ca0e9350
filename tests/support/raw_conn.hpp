// SPDX-License-Identifier: Apache-2.0
// Test support: the raw Unix-socket client of the protocol tests (docs/protocol.md): one
// connection, bytes or JSON lines out, reply lines in, each wait bounded.
#pragma once

#include <chrono>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

namespace plumb::testing {

// A connected stream socket to `path` (SOCK_CLOEXEC, optionally non-blocking); -1 when it
// cannot connect.
int connect_to(const std::string& path, bool nonblocking);

// What arrives on fd within timeout: a line, "" for EOF, nullopt for nothing.
std::optional<std::string> read_line(int fd, std::chrono::milliseconds timeout);

// One raw protocol connection, closed on destruction.
class Conn {
 public:
  explicit Conn(const std::string& path);
  ~Conn() { close_now(); }
  Conn(const Conn&) = delete;
  Conn& operator=(const Conn&) = delete;
  [[nodiscard]] bool ok() const { return fd_ >= 0; }
  [[nodiscard]] int fd() const { return fd_; }
  void close_now();
  // Writes all of `bytes` (MSG_NOSIGNAL); false when the peer stops taking them.
  bool send_raw(const std::string& bytes);
  // One request line: `request` dumped and a newline.
  bool send(const nlohmann::json& request) { return send_raw(request.dump() + "\n"); }
  // The next reply line parsed, or nullopt after timeout, on EOF or when it is not JSON.
  std::optional<nlohmann::json> reply(std::chrono::milliseconds timeout = std::chrono::seconds(5));
  // {"id", "method", "params"} (no "v": the daemon's default version) and its reply (5 s).
  std::optional<nlohmann::json> call(const std::string& method,
                                     const nlohmann::json& params = nlohmann::json::object(),
                                     int id = 1);
  // `request` as it stands and its reply.
  std::optional<nlohmann::json> call_request(
      const nlohmann::json& request, std::chrono::milliseconds timeout = std::chrono::seconds(10));

 private:
  int fd_ = -1;
  std::string buf_;
};

}  // namespace plumb::testing
