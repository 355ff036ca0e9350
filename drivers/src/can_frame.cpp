// SPDX-License-Identifier: Apache-2.0
// CanChannel: can_frame records over a CAN_RAW socket or a SOCK_SEQPACKET socketpair.
#include "plumb/drivers/can_frame.hpp"

#include <fmt/format.h>
#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "plumb/time.hpp"
#include "poll_timeout.hpp"

namespace plumb::drivers {

static_assert(sizeof(can_frame) == kCanRecordBytes, "struct can_frame is 16 bytes (linux/can.h)");

CanFrame make_frame(std::uint32_t id, bool extended, std::span<const std::uint8_t> bytes) {
  CanFrame f;
  f.id = id & (extended ? kCanExtIdMask : kCanStdIdMask);
  f.extended = extended;
  f.len = static_cast<std::uint8_t>(std::min(bytes.size(), kCanMaxData));
  std::copy_n(bytes.begin(), f.len, f.data.begin());
  return f;
}

bool matches(std::span<const CanFilter> filters, const CanFrame& f) noexcept {
  if (filters.empty()) return true;
  return std::any_of(filters.begin(), filters.end(), [&](const CanFilter& c) {
    return c.extended == f.extended && (f.id & c.mask) == (c.id & c.mask);
  });
}

std::array<std::uint8_t, kCanRecordBytes> to_record(const CanFrame& f) noexcept {
  can_frame k{};
  k.can_id = f.id | (f.extended ? CAN_EFF_FLAG : 0u) | (f.rtr ? CAN_RTR_FLAG : 0u);
  k.can_dlc = f.len;
  std::memcpy(k.data, f.data.data(), kCanMaxData);
  std::array<std::uint8_t, kCanRecordBytes> out{};
  std::memcpy(out.data(), &k, sizeof k);
  return out;
}

DriverResult<CanFrame> from_record(std::span<const std::uint8_t> record) {
  if (record.size() != sizeof(can_frame))
    return driver_fail(DriverErrc::framing, fmt::format("CAN record of {} bytes, expected {}",
                                                        record.size(), sizeof(can_frame)));
  can_frame k{};
  std::memcpy(&k, record.data(), sizeof k);
  if ((k.can_id & CAN_ERR_FLAG) != 0)
    return driver_fail(DriverErrc::framing, fmt::format("CAN error frame 0x{:08X}", k.can_id));
  if (k.can_dlc > kCanMaxData)
    return driver_fail(DriverErrc::framing, fmt::format("CAN DLC {} > 8", k.can_dlc));
  CanFrame f;
  f.extended = (k.can_id & CAN_EFF_FLAG) != 0;
  f.rtr = (k.can_id & CAN_RTR_FLAG) != 0;
  f.id = k.can_id & (f.extended ? CAN_EFF_MASK : CAN_SFF_MASK);
  f.len = k.can_dlc;
  std::memcpy(f.data.data(), k.data, kCanMaxData);
  return f;
}

CanChannel::CanChannel(UniqueFd fd, std::vector<CanFilter> filters)
    : fd_(std::move(fd)), filters_(std::move(filters)) {}

DriverResult<CanChannel> CanChannel::open_raw(const std::string& interface,
                                              std::vector<CanFilter> filters) {
  UniqueFd fd(::socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC | SOCK_NONBLOCK, CAN_RAW));
  if (!fd.valid()) {
    const int e = errno;
    return driver_fail(
        DriverErrc::port_unavailable,
        fmt::format("{}: socket(PF_CAN, SOCK_RAW, CAN_RAW): {}{}", interface, std::strerror(e),
                    e == EAFNOSUPPORT ? " (this kernel has no AF_CAN)" : ""));
  }
  ifreq ifr{};
  if (interface.empty() || interface.size() >= sizeof ifr.ifr_name)
    return driver_fail(DriverErrc::invalid_config,
                       fmt::format("bad CAN interface name '{}'", interface));
  std::memcpy(ifr.ifr_name, interface.c_str(), interface.size() + 1);
  if (::ioctl(fd.get(), SIOCGIFINDEX, &ifr) != 0)
    return driver_fail(DriverErrc::port_unavailable, fmt::format("{}: no such CAN interface: {}",
                                                                 interface, std::strerror(errno)));
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = ifr.ifr_ifindex;
  if (::bind(fd.get(), reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0)
    return driver_fail(DriverErrc::port_unavailable,
                       fmt::format("{}: bind: {}", interface, std::strerror(errno)));
  CanChannel ch(std::move(fd));
  ch.kernel_filters_ = true;
  ch.set_filters(std::move(filters));
  return ch;
}

DriverResult<std::pair<CanChannel, CanChannel>> CanChannel::socket_pair() {
  int sv[2] = {-1, -1};
  if (::socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC | SOCK_NONBLOCK, 0, sv) != 0)
    return driver_fail(DriverErrc::io_error, fmt::format("socketpair: {}", std::strerror(errno)));
  // A J1939 sensor sends every 10 ms: leave room for a few seconds of frames per reader.
  for (int fd : sv) {
    const int bytes = 1 << 20;
    (void)::setsockopt(fd, SOL_SOCKET, SO_SNDBUF, &bytes, sizeof bytes);
    (void)::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &bytes, sizeof bytes);
  }
  return std::pair<CanChannel, CanChannel>{CanChannel(UniqueFd(sv[0])),
                                           CanChannel(UniqueFd(sv[1]))};
}

namespace {
DriverResult<sockaddr_un> unix_address(const std::string& path) {
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  if (path.empty() || path.size() >= sizeof a.sun_path)
    return driver_fail(DriverErrc::invalid_config, fmt::format("bad socket path '{}'", path));
  std::memcpy(a.sun_path, path.c_str(), path.size() + 1);
  return a;
}
}  // namespace

DriverResult<UniqueFd> CanChannel::listen_unix(const std::string& path) {
  auto a = unix_address(path);
  if (!a) return unexpected(a.error());
  UniqueFd fd(::socket(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC | SOCK_NONBLOCK, 0));
  if (!fd.valid())
    return driver_fail(DriverErrc::io_error, fmt::format("socket: {}", std::strerror(errno)));
  ::unlink(path.c_str());
  if (::bind(fd.get(), reinterpret_cast<const sockaddr*>(&*a), sizeof *a) != 0 ||
      ::listen(fd.get(), 4) != 0)
    return driver_fail(DriverErrc::io_error,
                       fmt::format("{}: bind/listen: {}", path, std::strerror(errno)));
  return fd;
}

DriverResult<CanChannel> CanChannel::accept_unix(const UniqueFd& listener, MonoTime deadline) {
  for (;;) {
    UniqueFd fd(::accept4(listener.get(), nullptr, nullptr, SOCK_CLOEXEC | SOCK_NONBLOCK));
    if (fd.valid()) return CanChannel(std::move(fd));
    if (errno != EAGAIN && errno != EINTR)
      return driver_fail(DriverErrc::io_error, fmt::format("accept: {}", std::strerror(errno)));
    const Nanos left = deadline - mono_now();
    if (left <= Nanos(0))
      return driver_fail(DriverErrc::timeout, "no client connected before the deadline");
    pollfd p{listener.get(), POLLIN, 0};
    (void)::poll(&p, 1, static_cast<int>(ceil_ms(left)));
  }
}

DriverResult<CanChannel> CanChannel::connect_unix(const std::string& path,
                                                  std::vector<CanFilter> filters) {
  auto a = unix_address(path);
  if (!a) return unexpected(a.error());
  UniqueFd fd(::socket(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC | SOCK_NONBLOCK, 0));
  if (!fd.valid())
    return driver_fail(DriverErrc::io_error, fmt::format("socket: {}", std::strerror(errno)));
  if (::connect(fd.get(), reinterpret_cast<const sockaddr*>(&*a), sizeof *a) != 0)
    return driver_fail(DriverErrc::port_unavailable,
                       fmt::format("{}: connect: {}", path, std::strerror(errno)));
  return CanChannel(std::move(fd), std::move(filters));
}

DriverResult<CanChannel> CanChannel::open(const std::string& interface,
                                          std::vector<CanFilter> filters) {
  constexpr std::string_view kUnix = "unix:";
  if (interface.rfind(kUnix, 0) == 0)
    return connect_unix(interface.substr(kUnix.size()), std::move(filters));
  return open_raw(interface, std::move(filters));
}

void CanChannel::set_filters(std::vector<CanFilter> filters) {
  filters_ = std::move(filters);
  if (!kernel_filters_ || !fd_.valid()) return;
  std::vector<can_filter> k;
  for (const auto& f : filters_)
    k.push_back({f.id | (f.extended ? CAN_EFF_FLAG : 0u), f.mask | CAN_EFF_FLAG | CAN_RTR_FLAG});
  if (k.empty()) return;  // CAN_RAW default: receive everything
  if (::setsockopt(fd_.get(), SOL_CAN_RAW, CAN_RAW_FILTER, k.data(),
                   static_cast<socklen_t>(k.size() * sizeof(can_filter))) != 0)
    kernel_filters_ = false;  // the software filter below still applies
}

DriverStatus CanChannel::write(const CanFrame& f, MonoTime deadline) {
  if (!fd_.valid()) return driver_fail(DriverErrc::port_unavailable, "CAN channel closed");
  const auto rec = to_record(f);
  for (;;) {
    const ssize_t n = ::send(fd_.get(), rec.data(), rec.size(), MSG_NOSIGNAL);
    if (n == static_cast<ssize_t>(rec.size())) return {};
    if (n >= 0) return driver_fail(DriverErrc::io_error, "short CAN write");
    if (errno == EINTR) continue;
    if (errno == EPIPE || errno == ECONNRESET || errno == ENETDOWN || errno == ENXIO)
      return driver_fail(DriverErrc::port_unavailable,
                         fmt::format("CAN write: {}", std::strerror(errno)));
    if (errno != EAGAIN && errno != ENOBUFS)
      return driver_fail(DriverErrc::io_error, fmt::format("CAN write: {}", std::strerror(errno)));
    const int t = detail::poll_timeout_ms(deadline);
    if (t == 0)
      return driver_fail(DriverErrc::timeout, "CAN write: transmit queue full until the deadline");
    pollfd p{fd_.get(), POLLOUT, 0};
    (void)::poll(&p, 1, std::min(t, 5));  // ENOBUFS does not signal POLLOUT: poll briefly
  }
}

DriverResult<std::optional<CanFrame>> CanChannel::read(MonoTime deadline) {
  if (!fd_.valid()) return driver_fail(DriverErrc::port_unavailable, "CAN channel closed");
  std::uint8_t buf[kCanRecordBytes * 2];  // a longer record is detected, not truncated
  for (;;) {
    const ssize_t n = ::recv(fd_.get(), buf, sizeof buf, MSG_DONTWAIT);
    if (n > 0) {
      auto f = from_record(std::span(buf, static_cast<std::size_t>(n)));
      if (!f) return unexpected(f.error());
      if (!kernel_filters_ && !matches(filters_, *f)) continue;
      return std::optional<CanFrame>(*f);
    }
    if (n == 0) return driver_fail(DriverErrc::port_unavailable, "CAN peer closed the channel");
    if (errno == EINTR) continue;
    if (errno != EAGAIN)
      return driver_fail(errno == ENETDOWN ? DriverErrc::port_unavailable : DriverErrc::io_error,
                         fmt::format("CAN read: {}", std::strerror(errno)));
    const int t = detail::poll_timeout_ms(deadline);
    if (t == 0) return std::optional<CanFrame>{};
    pollfd p{fd_.get(), POLLIN, 0};
    const int r = ::poll(&p, 1, t);
    if (r < 0 && errno != EINTR)
      return driver_fail(DriverErrc::io_error, fmt::format("CAN poll: {}", std::strerror(errno)));
  }
}

}  // namespace plumb::drivers
