// SPDX-License-Identifier: Apache-2.0
#include "raw_conn.hpp"

#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cstring>

namespace plumb::testing {

int connect_to(const std::string& path, bool nonblocking) {
  const int fd =
      ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC | (nonblocking ? SOCK_NONBLOCK : 0), 0);
  if (fd < 0) return -1;
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  std::strncpy(a.sun_path, path.c_str(), sizeof(a.sun_path) - 1);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

namespace {

// Milliseconds left until `end`, at least 0.
int left_ms(std::chrono::steady_clock::time_point end) {
  const auto left =
      std::chrono::duration_cast<std::chrono::milliseconds>(end - std::chrono::steady_clock::now());
  return left.count() > 0 ? static_cast<int>(left.count()) : 0;
}

// Appends what one recv brings within the time left; the bytes read, 0 for EOF, -1 for none.
ssize_t recv_some(int fd, std::string& into, std::chrono::steady_clock::time_point end) {
  const int left = left_ms(end);
  if (fd < 0 || left <= 0) return -1;
  pollfd p{fd, POLLIN, 0};
  if (::poll(&p, 1, left) <= 0) return -1;
  char b[65536];
  const ssize_t n = ::recv(fd, b, sizeof b, 0);
  if (n > 0) into.append(b, static_cast<std::size_t>(n));
  return n < 0 ? 0 : n;  // a reset counts as EOF
}

}  // namespace

std::optional<std::string> read_line(int fd, std::chrono::milliseconds timeout) {
  std::string got;
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (got.find('\n') == std::string::npos) {
    const ssize_t n = recv_some(fd, got, end);
    if (n < 0) return std::nullopt;
    if (n == 0) return got;  // EOF (or reset): what came so far
  }
  return got.substr(0, got.find('\n'));
}

Conn::Conn(const std::string& path) : fd_(connect_to(path, false)) {}

void Conn::close_now() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

bool Conn::send_raw(const std::string& bytes) {
  std::size_t off = 0;
  while (off < bytes.size()) {
    const ssize_t w = ::send(fd_, bytes.data() + off, bytes.size() - off, MSG_NOSIGNAL);
    if (w <= 0) return false;
    off += static_cast<std::size_t>(w);
  }
  return true;
}

std::optional<nlohmann::json> Conn::reply(std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    if (auto nl = buf_.find('\n'); nl != std::string::npos) {
      auto j = nlohmann::json::parse(buf_.substr(0, nl), nullptr, false);
      buf_.erase(0, nl + 1);
      if (j.is_discarded()) return std::nullopt;
      return j;
    }
    if (recv_some(fd_, buf_, end) <= 0) return std::nullopt;
  }
}

std::optional<nlohmann::json> Conn::call(const std::string& method, const nlohmann::json& params,
                                         int id) {
  return call_request({{"id", id}, {"method", method}, {"params", params}},
                      std::chrono::seconds(5));
}

std::optional<nlohmann::json> Conn::call_request(const nlohmann::json& request,
                                                 std::chrono::milliseconds timeout) {
  if (!send(request)) return std::nullopt;
  return reply(timeout);
}

}  // namespace plumb::testing
