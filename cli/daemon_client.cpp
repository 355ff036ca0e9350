// SPDX-License-Identifier: Apache-2.0
// plumbctl's socket client for plumbd and the daemon commands' time formats (daemon_client.hpp).
#include "daemon_client.hpp"

#include "permission_hint.hpp"

#include <fmt/format.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <ctime>

namespace plumbctl {
namespace {

constexpr std::int64_t kNsPerS = 1'000'000'000;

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

SocketFd& SocketFd::operator=(SocketFd&& o) noexcept {
  if (this != &o) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = o.release();
  }
  return *this;
}

SocketFd::~SocketFd() {
  if (fd_ >= 0) ::close(fd_);
}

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
  SocketFd fd(::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0));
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
    const ssize_t w = ::send(fd_.get(), data.data() + off, data.size() - off, MSG_NOSIGNAL | MSG_DONTWAIT);
    if (w >= 0) {
      off += static_cast<std::size_t>(w);
      continue;
    }
    if (errno == EINTR) continue;
    if (errno == EAGAIN || errno == EWOULDBLOCK) {
      if (!wait_fd(fd_.get(), POLLOUT, timeout_ms)) return cfail(ClientErrc::timeout, "the daemon does not read");
      continue;
    }
    if (errno == EPIPE || errno == ECONNRESET) return cfail(ClientErrc::closed, "the daemon closed the connection");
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
      return cfail(ClientErrc::timeout, fmt::format("no answer from plumbd within {} ms", timeout_ms));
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

std::string format_local_time(std::int64_t utc_ns) {
  const std::time_t t = static_cast<std::time_t>(utc_ns / kNsPerS);
  std::tm tm{};
  localtime_r(&t, &tm);
  char buf[64];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%S", &tm);
  return buf;
}

std::string format_utc_iso(std::int64_t utc_ns) {
  std::int64_t s = utc_ns / kNsPerS;
  std::int64_t ms = (utc_ns % kNsPerS) / 1'000'000;
  if (ms < 0) {
    ms += 1000;
    --s;
  }
  const std::time_t t = static_cast<std::time_t>(s);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[64];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  return fmt::format("{}.{:03}Z", buf, ms);
}

plumb::Result<std::int64_t> parse_time_arg(const std::string& text, std::int64_t now_utc_ns) {
  auto bad = [&] {
    return plumb::fail(plumb::Errc::invalid_argument,
                       fmt::format("time '{}': use now, -30d, -12h, -15m, -90s, 2026-12-12, "
                                   "2026-12-12T21:30[:05] (local) or 2026-12-12T21:30:05Z (UTC)",
                                   text));
  };
  if (text == "now") return now_utc_ns;
  if (!text.empty() && text[0] == '-') {
    char* end = nullptr;
    const long long n = std::strtoll(text.c_str() + 1, &end, 10);
    if (end == text.c_str() + 1 || n < 0 || std::strlen(end) != 1) return bad();
    std::int64_t unit_s = 0;
    switch (*end) {
      case 's': unit_s = 1; break;
      case 'm': unit_s = 60; break;
      case 'h': unit_s = 3600; break;
      case 'd': unit_s = 86400; break;
      default: return bad();
    }
    return now_utc_ns - static_cast<std::int64_t>(n) * unit_s * kNsPerS;
  }
  std::tm tm{};
  int y = 0, mo = 0, d = 0, h = 0, mi = 0, sec = 0;
  char tail[8] = {};
  int n = std::sscanf(text.c_str(), "%4d-%2d-%2dT%2d:%2d:%2d%7s", &y, &mo, &d, &h, &mi, &sec, tail);
  bool utc = false;
  if (n >= 6) {
    utc = std::strcmp(tail, "Z") == 0;
    if (n == 7 && !utc) return bad();
  } else {
    sec = 0;
    tail[0] = '\0';
    n = std::sscanf(text.c_str(), "%4d-%2d-%2dT%2d:%2d%7s", &y, &mo, &d, &h, &mi, tail);
    if (n >= 5) {
      utc = std::strcmp(tail, "Z") == 0;
      if (n == 6 && !utc) return bad();
    } else {
      h = mi = 0;
      tail[0] = '\0';
      n = std::sscanf(text.c_str(), "%4d-%2d-%2d%7s", &y, &mo, &d, tail);
      if (n != 3) return bad();
    }
  }
  if (mo < 1 || mo > 12 || d < 1 || d > 31 || h > 23 || mi > 59 || sec > 60) return bad();
  tm.tm_year = y - 1900;
  tm.tm_mon = mo - 1;
  tm.tm_mday = d;
  tm.tm_hour = h;
  tm.tm_min = mi;
  tm.tm_sec = sec;
  tm.tm_isdst = -1;
  const std::time_t t = utc ? timegm(&tm) : mktime(&tm);
  if (t == static_cast<std::time_t>(-1)) return bad();
  return static_cast<std::int64_t>(t) * kNsPerS;
}

}  // namespace plumbctl
