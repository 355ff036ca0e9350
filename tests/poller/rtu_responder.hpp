// SPDX-License-Identifier: Apache-2.0
// Test support: a pty pair and a tiny Modbus RTU responder thread answering WitMotion reads.
#pragma once

#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <pty.h>
#include <termios.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "fake_bus.hpp"
#include "plumb/drivers/modbus_codec.hpp"
#include "plumb/drivers/serial_port.hpp"

namespace plumb::poller::test {

inline constexpr std::uint8_t kGood = 0x50;     // WitMotion default slave (docs/devices.md §1)
inline constexpr std::uint8_t kSilent = 0x51;   // never answers
inline constexpr std::uint8_t kTrickle = 0x52;  // answers one byte every kTrickleByteMs

// Answers WitMotion reads of 0x3D..0x40 on the pty master: roll 10 deg, pitch -5 deg, 21.5 C.
class Responder {
 public:
  explicit Responder(int master) : master_(master) {
    thread_ = std::thread([this] { run(); });
  }
  ~Responder() {
    stop_ = true;
    thread_.join();
  }
  std::int64_t trickle_byte_ms = 30;

 private:
  void run() {
    std::vector<std::uint8_t> buf;
    while (!stop_) {
      pollfd p{master_, POLLIN, 0};
      if (::poll(&p, 1, 10) <= 0) continue;
      std::uint8_t tmp[64];
      const ssize_t n = ::read(master_, tmp, sizeof tmp);
      if (n <= 0) continue;
      buf.insert(buf.end(), tmp, tmp + n);
      while (buf.size() >= 8) {  // a read request is 8 bytes (MB App Protocol §6.3)
        auto req = drivers::modbus::decode_read_request(std::span(buf.data(), 8));
        buf.erase(buf.begin(), buf.begin() + 8);
        if (!req || req->address == kSilent) continue;
        std::vector<std::uint16_t> regs(req->count, 0);
        const auto deg = [](double d) {
          return static_cast<std::uint16_t>(static_cast<std::int16_t>(d / 180.0 * 32768.0));
        };
        if (req->count >= 4) {
          regs[0] = deg(10.0);
          regs[1] = deg(-5.0);
          regs[3] = 2150;
        }
        const auto reply = drivers::modbus::encode_read_response(req->address, req->function, regs);
        if (req->address == kTrickle) {
          for (auto b : reply) {
            (void)!::write(master_, &b, 1);
            sleep_ms(trickle_byte_ms);
          }
        } else {
          (void)!::write(master_, reply.data(), reply.size());
        }
      }
    }
  }
  int master_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

inline std::string fmt_id(std::uint8_t a) { return "slave-" + std::to_string(a); }

struct Pty {
  UniqueFd master;
  UniqueFd slave_hold;  // keeps the slave side alive between driver opens
  std::string slave_path;
};

inline Pty open_pty() {
  int m = -1, s = -1;
  char name[256] = {};
  EXPECT_EQ(::openpty(&m, &s, name, nullptr, nullptr), 0) << std::strerror(errno);
  termios t{};
  ::tcgetattr(s, &t);
  ::cfmakeraw(&t);
  ::tcsetattr(s, TCSANOW, &t);
  return {UniqueFd(m), UniqueFd(s), name};
}

}  // namespace plumb::poller::test
