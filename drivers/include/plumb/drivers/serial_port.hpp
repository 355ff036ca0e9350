// SPDX-License-Identifier: Apache-2.0
// The fd-level seam under the drivers: a move-only fd, port locking and raw termios I/O.
#pragma once

#include <cstdint>
#include <span>
#include <string>

#include "plumb/drivers/driver.hpp"
#include "plumb/time.hpp"
#include "plumb/unique_fd.hpp"

namespace plumb::drivers {

using plumb::UniqueFd;  // plumb/unique_fd.hpp

// Opens `path` only to hold an exclusive, non-blocking flock(2) on it (advisory: every plumb
// program takes it). port_busy if another process holds the lock, or has set TIOCEXCL.
DriverResult<UniqueFd> lock_port(const std::string& path);
// TIOCEXCL on (after the I/O fd is open) / off (before closing it); see serial_port.cpp.
void set_exclusive(int fd, bool on) noexcept;

// termios speed constant of a standard baud rate (invalid_config otherwise).
DriverResult<unsigned> baud_constant(int baud);
// Validates parity/data/stop bits.
DriverStatus check_serial(const SerialSettings& s);

// A raw serial port opened with our own termios (used by the BCD driver).
class SerialPort {
 public:
  static DriverResult<SerialPort> open(const SerialSettings& settings, bool lock);

  SerialPort() = default;
  SerialPort(SerialPort&&) noexcept = default;
  SerialPort& operator=(SerialPort&& o) noexcept {
    if (this != &o) {
      close();
      lock_ = std::move(o.lock_);
      fd_ = std::move(o.fd_);
    }
    return *this;
  }
  SerialPort(const SerialPort&) = delete;
  SerialPort& operator=(const SerialPort&) = delete;
  ~SerialPort() { close(); }

  [[nodiscard]] int fd() const noexcept { return fd_.get(); }
  [[nodiscard]] bool valid() const noexcept { return fd_.valid(); }
  void close() noexcept {
    set_exclusive(fd_.get(), false);
    fd_.reset();
    lock_.reset();
  }

  // Discards unread input.
  void flush_input() noexcept;
  // Waits until everything written has been transmitted (tcdrain(3)).
  void drain_output() noexcept;
  // Writes everything before the deadline.
  DriverStatus write_all(std::span<const std::uint8_t> bytes, MonoTime deadline);
  // Reads whatever arrives, waiting until the deadline; returns the number of bytes
  // (0 at the deadline). port_unavailable on hang-up (EIO/POLLHUP).
  DriverResult<std::size_t> read_some(std::span<std::uint8_t> buf, MonoTime deadline);

 private:
  UniqueFd lock_;
  UniqueFd fd_;
};

}  // namespace plumb::drivers
