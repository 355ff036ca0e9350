// SPDX-License-Identifier: Apache-2.0
// Serial reads of the RTU buses: draining a line until it is quiet and tidying it after a
// failed transaction (Modbus and BCD), one Modbus reply read with an overall bound, and
// libmodbus's errno as a DriverError (modbus_rtu_io.hpp, bus_common.hpp).
#include "modbus_rtu_io.hpp"

#include <fmt/format.h>
#include <modbus/modbus.h>
#include <poll.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>

#include "plumb/drivers/modbus_codec.hpp"

namespace plumb::drivers::detail {

void drain_until_quiet(int fd, Nanos quiet, MonoTime deadline) {
  std::uint8_t junk[256];
  MonoTime quiet_until = mono_now() + quiet;
  for (;;) {
    const MonoTime now = mono_now();
    const MonoTime until = std::min(quiet_until, deadline);
    if (now >= until) return;
    pollfd p{fd, POLLIN, 0};
    const int t = static_cast<int>(ceil_ms(until - now));
    const int r = ::poll(&p, 1, t);
    if (r <= 0) {
      if (r < 0 && errno == EINTR) continue;
      return;
    }
    const ssize_t n = ::read(fd, junk, sizeof junk);
    if (n <= 0) return;
    quiet_until = mono_now() + quiet;
  }
}

bool recover_line(DriverErrc code, int fd, const SerialSettings& serial, MonoTime deadline) {
  switch (after_failure(code)) {
    case AfterFailure::close:
      spdlog::warn("{}: port lost, closing it", serial.device);
      return true;
    case AfterFailure::drain:
      drain_until_quiet(fd, frame_quiet(serial), deadline);
      return false;
    case AfterFailure::keep:
      return false;
  }
  return false;
}

ReplyRead read_reply(int fd, std::uint8_t function, std::uint16_t count, Nanos response_timeout,
                     Nanos byte_timeout, MonoTime deadline) {
  ReplyRead r;
  std::size_t want = 5u + 2u * count;
  MonoTime until = std::min(deadline, mono_now() + response_timeout);
  while (r.frame.size() < want) {
    const MonoTime now = mono_now();
    if (now >= until) {
      r.deadline_hit = until == deadline;
      return r;
    }
    const timespec ts = detail::to_timespec(until - now);
    pollfd p{fd, POLLIN, 0};
    const int n = ::ppoll(&p, 1, &ts, nullptr);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) continue;  // timed out: the loop head decides
    std::uint8_t buf[modbus::kMaxAduBytes];
    const ssize_t got = ::read(fd, buf, want - r.frame.size());
    if (got < 0 && (errno == EINTR || errno == EAGAIN)) continue;
    if (got <= 0) {
      r.error = got == 0 ? ECONNRESET : errno;  // EIO: a pty whose master went away
      return r;
    }
    r.frame.insert(r.frame.end(), buf, buf + got);
    if (r.frame.size() >= 2 && r.frame[1] == (function | modbus::kExceptionBit)) want = 5;
    until = std::min(deadline, mono_now() + byte_timeout);
  }
  r.complete = true;
  return r;
}

DriverError map_errno(int e, const std::string& who) {
  if (e >= EMBXILFUN && e <= EMBXGTAR) {
    const auto code = static_cast<std::uint8_t>(e - MODBUS_ENOBASE);
    return {DriverErrc::modbus_exception,
            fmt::format("{}: Modbus exception {} ({})", who, code, modbus_strerror(e)), code};
  }
  switch (e) {
    case ETIMEDOUT:
      return {DriverErrc::timeout, fmt::format("{}: no complete reply", who), 0};
    case EMBBADCRC:
      return {DriverErrc::checksum, fmt::format("{}: CRC mismatch", who), 0};
    case EMBBADSLAVE:
      return {DriverErrc::wrong_address, fmt::format("{}: reply from another slave", who), 0};
    case EMBBADDATA:
    case EMBMDATA:
    case EMBBADEXC:
    case EMBUNKEXC:
      return {DriverErrc::framing, fmt::format("{}: {}", who, modbus_strerror(e)), 0};
    case EIO:
    case EBADF:
    case ENXIO:
    case ENODEV:
    case EPIPE:
    case ECONNRESET:  // read(2) on a pty whose master went away
      return {DriverErrc::port_unavailable,
              fmt::format("{}: port lost: {}", who, modbus_strerror(e)), 0};
    default:
      return {DriverErrc::io_error, fmt::format("{}: {}", who, modbus_strerror(e)), 0};
  }
}

}  // namespace plumb::drivers::detail
