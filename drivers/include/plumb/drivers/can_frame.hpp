// SPDX-License-Identifier: Apache-2.0
// CAN frames and the fd-level CAN channel: a CAN_RAW socket, or any fd carrying can_frame records.
//
// docs/devices.md §5: this kernel has no AF_CAN. Every CAN driver therefore talks to a CanChannel,
// which reads and writes whole `struct can_frame` records (linux/can.h, 16 bytes) on an fd:
// a CAN_RAW socket bound to an interface in production, one end of an AF_UNIX
// SOCK_SEQPACKET socketpair in tests and under plumbsim. Filters are installed in the kernel
// on a CAN_RAW socket and applied by the channel itself on every other fd, so the frame code
// above sees the same traffic either way.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "plumb/drivers/driver.hpp"
#include "plumb/drivers/serial_port.hpp"
#include "plumb/time.hpp"

namespace plumb::drivers {

inline constexpr std::uint32_t kCanStdIdMask = 0x7FF;       // 11-bit identifier (ISO 11898-1)
inline constexpr std::uint32_t kCanExtIdMask = 0x1FFFFFFF;  // 29-bit identifier
inline constexpr std::size_t kCanMaxData = 8;               // classical CAN payload

struct CanFrame {
  std::uint32_t id = 0;  // 11 or 29 bits, without flags
  bool extended = false;
  bool rtr = false;
  std::uint8_t len = 0;  // 0..8
  std::array<std::uint8_t, kCanMaxData> data{};

  [[nodiscard]] std::span<const std::uint8_t> payload() const noexcept {
    return {data.data(), len};
  }
  friend bool operator==(const CanFrame&, const CanFrame&) = default;
};

// A frame from bytes (len = bytes.size(), at most 8).
CanFrame make_frame(std::uint32_t id, bool extended, std::span<const std::uint8_t> bytes);

// Accepts a frame when (frame.id & mask) == (id & mask) and the id widths match
// (can(7) CAN_RAW_FILTER semantics).
struct CanFilter {
  std::uint32_t id = 0;
  std::uint32_t mask = 0;
  bool extended = false;
};
[[nodiscard]] bool matches(std::span<const CanFilter> filters, const CanFrame& f) noexcept;

// The wire record: struct can_frame (linux/can.h), exactly 16 bytes.
inline constexpr std::size_t kCanRecordBytes = 16;
std::array<std::uint8_t, kCanRecordBytes> to_record(const CanFrame& f) noexcept;
// framing error for a wrong size, a DLC > 8 or an error frame.
DriverResult<CanFrame> from_record(std::span<const std::uint8_t> record);

class CanChannel {
 public:
  CanChannel() = default;
  explicit CanChannel(UniqueFd fd, std::vector<CanFilter> filters = {});

  // A CAN_RAW socket bound to `interface` with kernel filters. port_unavailable with the
  // reason where the kernel has no AF_CAN (EAFNOSUPPORT, docs/devices.md §5) or no such interface.
  static DriverResult<CanChannel> open_raw(const std::string& interface,
                                           std::vector<CanFilter> filters);
  // Two connected ends of an AF_UNIX SOCK_SEQPACKET socketpair (tests, plumbsim).
  static DriverResult<std::pair<CanChannel, CanChannel>> socket_pair();
  // A simulated segment served on a filesystem socket: `listen_unix` binds an AF_UNIX
  // SOCK_SEQPACKET listener at path (replacing a stale one), `accept_unix` takes one client
  // before the deadline, `connect_unix` is the client (the CAN buses use it for an interface
  // named "unix:PATH").
  static DriverResult<UniqueFd> listen_unix(const std::string& path);
  static DriverResult<CanChannel> accept_unix(const UniqueFd& listener, MonoTime deadline);
  static DriverResult<CanChannel> connect_unix(const std::string& path,
                                               std::vector<CanFilter> filters);
  // open_raw(interface), or connect_unix for "unix:PATH".
  static DriverResult<CanChannel> open(const std::string& interface,
                                       std::vector<CanFilter> filters);

  [[nodiscard]] bool valid() const noexcept { return fd_.valid(); }
  [[nodiscard]] int fd() const noexcept { return fd_.get(); }
  void close() noexcept { fd_.reset(); }
  void set_filters(std::vector<CanFilter> filters);  // installs kernel filters on CAN_RAW

  DriverStatus write(const CanFrame& f, MonoTime deadline);
  // The next frame that passes the filters, or nullopt at the deadline (MonoTime{} = do not
  // wait). port_unavailable when the peer has gone (EOF).
  DriverResult<std::optional<CanFrame>> read(MonoTime deadline);

 private:
  UniqueFd fd_;
  std::vector<CanFilter> filters_;
  bool kernel_filters_ = false;
};

}  // namespace plumb::drivers
