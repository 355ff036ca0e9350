// SPDX-License-Identifier: Apache-2.0
// Helpers for the libFuzzer targets: take parameters from the front of the input.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "plumb/drivers/can_frame.hpp"

namespace plumb::fuzz {

class Input {
 public:
  Input(const std::uint8_t* data, std::size_t size) : d_(data), n_(size) {}
  std::uint8_t byte() {
    if (n_ == 0) return 0;
    --n_;
    return *d_++;
  }
  std::uint16_t u16() { return static_cast<std::uint16_t>(byte() | (byte() << 8)); }
  std::uint32_t u32() { return u16() | (static_cast<std::uint32_t>(u16()) << 16); }
  std::span<const std::uint8_t> rest() const { return {d_, n_}; }

  // A CAN frame: 4 id bytes (bit 31 = extended), a length byte, up to 8 data bytes.
  drivers::CanFrame frame() {
    const std::uint32_t raw = u32();
    const bool ext = (raw & 0x80000000u) != 0;
    const std::uint8_t len = byte() % 9;
    std::uint8_t b[8] = {};
    for (std::uint8_t k = 0; k < len; ++k) b[k] = byte();
    return drivers::make_frame(raw, ext, std::span(b, len));
  }

 private:
  const std::uint8_t* d_;
  std::size_t n_;
};

}  // namespace plumb::fuzz
