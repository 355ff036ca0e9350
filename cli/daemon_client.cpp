// SPDX-License-Identifier: Apache-2.0
// plumbctl's socket client for plumbd and the daemon commands' time formats (daemon_client.hpp).
#include "daemon_client.hpp"

#include <fmt/format.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <ctime>

#include "permission_hint.hpp"
#include "plumb/time_text.hpp"
#include "time_args.hpp"

namespace plumbctl {
namespace {

plumb::Unexpected<ClientError> cfail(ClientErrc code, std::string message) {
  return plumb::unexpected(ClientError{code, std::move(message)});
}

bool wait_fd(int fd, short events, int timeout_ms) {
  pollfd p{fd, events, 0};
  int r = 0;
  do {
    r = ::poll(&p, 1, timeout_ms);
  } while (r < 0 && errno == EINTR);
  return r > 0;
}

}  // namespace

std::string default_socket_path() {
  if (const char* p = std::getenv("PLUMB_SOCKET"); p != nullptr && *p != '\0') return p;
  return "/run/plumb/plumbd.sock";
}

plumb::Result<DaemonClient, ClientError> DaemonClient::connect(const std::string& path) {
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  if (path.empty() || path.size() >= sizeof(addr.sun_path)) {
    return cfail(ClientErrc::io, fmt::format("socket path '{}' is empty or too long", path));
  }
  std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
  UniqueFd fd(::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0));
  if (fd.get() < 0) return cfail(ClientErrc::io, fmt::format("socket: {}", std::strerror(errno)));
  if (::connect(fd.get(), reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
    const int e = errno;
    if (e == ENOENT || e == ECONNREFUSED || e == ENOTDIR) {
      return cfail(ClientErrc::not_running,
                   fmt::format("plumbd is not running (nothing answers on {}); start it with "
                               "'systemctl start plumbd', or name another socket with --socket "
                               "or PLUMB_SOCKET",
                               path));
    }
    if (e == EACCES || e == EPERM) {
      return cfail(ClientErrc::permission, permission_hint(path));
    }
    return cfail(ClientErrc::io, fmt::format("connect {}: {}", path, std::strerror(e)));
  }
  return DaemonClient(std::move(fd));
}

plumb::Result<void, ClientError> DaemonClient::send_line(const std::string& line, int timeout_ms) {
  std::string data = line + "\n";
  std::size_t off = 0;
  while (off < data.size()) {
    const ssize_t w =
        ::send(fd_.get(), data.data() + off, data.size() - off, MSG_NOSIGNAL | MSG_DONTWAIT);
    if (w >= 0) {
      off += static_cast<std::size_t>(w);
      continue;
    }
    if (errno == EINTR) continue;
    if (errno == EAGAIN || errno == EWOULDBLOCK) {
      if (!wait_fd(fd_.get(), POLLOUT, timeout_ms))
        return cfail(ClientErrc::timeout, "the daemon does not read");
      continue;
    }
    if (errno == EPIPE || errno == ECONNRESET)
      return cfail(ClientErrc::closed, "the daemon closed the connection");
    return cfail(ClientErrc::io, fmt::format("send: {}", std::strerror(errno)));
  }
  return {};
}

plumb::Result<std::string, ClientError> DaemonClient::read_line(int timeout_ms) {
  for (;;) {
    if (const auto nl = buffer_.find('\n'); nl != std::string::npos) {
      std::string line = buffer_.substr(0, nl);
      buffer_.erase(0, nl + 1);
      return line;
    }
    if (!wait_fd(fd_.get(), POLLIN, timeout_ms)) {
      return cfail(ClientErrc::timeout,
                   fmt::format("no answer from plumbd within {} ms", timeout_ms));
    }
    char buf[65536];
    const ssize_t r = ::recv(fd_.get(), buf, sizeof buf, 0);
    if (r == 0) return cfail(ClientErrc::closed, "plumbd closed the connection");
    if (r < 0) {
      if (errno == EINTR || errno == EAGAIN) continue;
      return cfail(ClientErrc::io, fmt::format("recv: {}", std::strerror(errno)));
    }
    buffer_.append(buf, static_cast<std::size_t>(r));
  }
}

std::string format_local_time(std::int64_t utc_ns) { return table_time(utc_ns); }

std::string format_utc_iso(std::int64_t utc_ns) { return plumb::format_rfc3339_utc_ms(utc_ns); }

plumb::Result<std::int64_t> parse_time_arg(const std::string& text, std::int64_t now_utc_ns) {
  return parse_cli_time(text, now_utc_ns);
}

}  // namespace plumbctl
