// SPDX-License-Identifier: Apache-2.0
// Port locking and raw termios I/O for the drivers (POSIX termios(3), flock(2), tty_ioctl(4)).
#include "plumb/drivers/serial_port.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <poll.h>
#include <sys/file.h>
#include <sys/ioctl.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "plumb/time.hpp"
#include "poll_timeout.hpp"

namespace plumb::drivers {

DriverResult<UniqueFd> lock_port(const std::string& path) {
  UniqueFd fd(::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC));
  if (!fd.valid()) {
    const int e = errno;
    if (e == EBUSY)  // another process set TIOCEXCL
      return driver_fail(DriverErrc::port_busy,
                         fmt::format("{}: held by another process (TIOCEXCL)", path));
    return driver_fail(DriverErrc::port_unavailable, fmt::format("{}: {}", path, std::strerror(e)));
  }
  if (::flock(fd.get(), LOCK_EX | LOCK_NB) != 0) {
    const int e = errno;
    if (e == EWOULDBLOCK)
      return driver_fail(DriverErrc::port_busy,
                         fmt::format("{}: locked by another process (flock)", path));
    return driver_fail(DriverErrc::io_error, fmt::format("{}: flock: {}", path, std::strerror(e)));
  }
  return fd;
}

void set_exclusive(int fd, bool on) noexcept {
  // TIOCEXCL: further open(2)s of this tty fail with EBUSY except for root (tty_ioctl(4)).
  // Set only after the process's own I/O fd is open (it would refuse that open too), and
  // cleared before closing: on a pty whose other side stays open the flag would outlive us.
  if (fd >= 0) (void)::ioctl(fd, on ? TIOCEXCL : TIOCNXCL);
}

namespace {

// The rates termios(3) has a constant for, in the order of the error message below.
struct BaudRate {
  int baud;
  unsigned constant;
};
constexpr BaudRate kBaudRates[] = {{1200, B1200},   {2400, B2400},     {4800, B4800},
                                   {9600, B9600},   {19200, B19200},   {38400, B38400},
                                   {57600, B57600}, {115200, B115200}, {230400, B230400}};

}  // namespace

DriverResult<unsigned> baud_constant(int baud) {
  for (const auto& rate : kBaudRates)
    if (rate.baud == baud) return rate.constant;
  return driver_fail(DriverErrc::invalid_config,
                     fmt::format("baud {} is not one of 1200, 2400, 4800, 9600, 19200, 38400, "
                                 "57600, 115200, 230400",
                                 baud));
}

DriverStatus check_serial(const SerialSettings& s) {
  if (s.device.empty()) return driver_fail(DriverErrc::invalid_config, "no serial device given");
  if (auto b = baud_constant(s.baud); !b) return unexpected(b.error());
  if (s.parity != 'N' && s.parity != 'E' && s.parity != 'O')
    return driver_fail(DriverErrc::invalid_config,
                       fmt::format("parity '{}' is not N, E or O", s.parity));
  if (s.data_bits < 5 || s.data_bits > 8)
    return driver_fail(DriverErrc::invalid_config,
                       fmt::format("data bits {} not in 5..8", s.data_bits));
  if (s.stop_bits != 1 && s.stop_bits != 2)
    return driver_fail(DriverErrc::invalid_config,
                       fmt::format("stop bits {} not 1 or 2", s.stop_bits));
  return {};
}

DriverResult<SerialPort> SerialPort::open(const SerialSettings& s, bool lock) {
  if (auto c = check_serial(s); !c) return unexpected(c.error());
  SerialPort port;
  if (lock) {
    auto l = lock_port(s.device);
    if (!l) return unexpected(l.error());
    port.lock_ = std::move(*l);
  }
  port.fd_.reset(::open(s.device.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC));
  if (!port.fd_.valid()) {
    const int e = errno;
    return driver_fail(e == EBUSY ? DriverErrc::port_busy : DriverErrc::port_unavailable,
                       fmt::format("{}: {}", s.device, std::strerror(e)));
  }
  termios tio{};
  if (::tcgetattr(port.fd_.get(), &tio) != 0)
    return driver_fail(DriverErrc::port_unavailable,
                       fmt::format("{}: not a tty: {}", s.device, std::strerror(errno)));
  ::cfmakeraw(&tio);
  tio.c_cflag |= CLOCAL | CREAD;
  tio.c_cflag &= ~static_cast<tcflag_t>(CSIZE | PARENB | PARODD | CSTOPB | CRTSCTS);
  switch (s.data_bits) {
    case 5:
      tio.c_cflag |= CS5;
      break;
    case 6:
      tio.c_cflag |= CS6;
      break;
    case 7:
      tio.c_cflag |= CS7;
      break;
    default:
      tio.c_cflag |= CS8;
      break;
  }
  if (s.parity == 'E') tio.c_cflag |= PARENB;
  if (s.parity == 'O') tio.c_cflag |= PARENB | PARODD;
  if (s.stop_bits == 2) tio.c_cflag |= CSTOPB;
  tio.c_cc[VMIN] = 0;
  tio.c_cc[VTIME] = 0;
  const auto speed = static_cast<speed_t>(*baud_constant(s.baud));
  ::cfsetispeed(&tio, speed);
  ::cfsetospeed(&tio, speed);
  if (::tcsetattr(port.fd_.get(), TCSANOW, &tio) != 0)
    return driver_fail(DriverErrc::io_error,
                       fmt::format("{}: tcsetattr: {}", s.device, std::strerror(errno)));
  set_exclusive(port.fd_.get(), true);
  port.flush_input();
  return port;
}

void SerialPort::drain_output() noexcept {
  if (fd_.valid()) ::tcdrain(fd_.get());
}

void SerialPort::flush_input() noexcept {
  if (fd_.valid()) ::tcflush(fd_.get(), TCIFLUSH);
}

DriverStatus SerialPort::write_all(std::span<const std::uint8_t> bytes, MonoTime deadline) {
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd_.get(), bytes.data() + done, bytes.size() - done);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && errno != EAGAIN)
      return driver_fail(errno == EIO ? DriverErrc::port_unavailable : DriverErrc::io_error,
                         fmt::format("write: {}", std::strerror(errno)));
    pollfd p{fd_.get(), POLLOUT, 0};
    const int t = detail::poll_timeout_ms(deadline);
    if (t == 0) return driver_fail(DriverErrc::timeout, "write did not finish before the deadline");
    if (::poll(&p, 1, t) < 0 && errno != EINTR)
      return driver_fail(DriverErrc::io_error, fmt::format("poll: {}", std::strerror(errno)));
  }
  return {};
}

DriverResult<std::size_t> SerialPort::read_some(std::span<std::uint8_t> buf, MonoTime deadline) {
  for (;;) {
    const ssize_t n = ::read(fd_.get(), buf.data(), buf.size());
    if (n > 0) return static_cast<std::size_t>(n);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && errno == EIO)  // tty hung up (pty master closed, USB adapter gone)
      return driver_fail(DriverErrc::port_unavailable, "port hung up (EIO)");
    if (n < 0 && errno != EAGAIN)
      return driver_fail(DriverErrc::io_error, fmt::format("read: {}", std::strerror(errno)));
    const int t = detail::poll_timeout_ms(deadline);
    if (t == 0) return std::size_t{0};
    pollfd p{fd_.get(), POLLIN, 0};
    const int r = ::poll(&p, 1, t);
    if (r < 0 && errno != EINTR)
      return driver_fail(DriverErrc::io_error, fmt::format("poll: {}", std::strerror(errno)));
    if (r > 0 && (p.revents & (POLLHUP | POLLERR)) && !(p.revents & POLLIN))
      return driver_fail(DriverErrc::port_unavailable, "port hung up");
  }
}

}  // namespace plumb::drivers
