// SPDX-License-Identifier: Apache-2.0
// libFuzzer target: Modbus RTU read request/response and register-field decoding.
#include <cstdint>
#include <vector>

#include "fuzz_util.hpp"
#include "plumb/drivers/modbus_codec.hpp"

using namespace plumb::drivers;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  plumb::fuzz::Input in(data, size);
  const std::uint8_t address = in.byte();
  const std::uint8_t function =
      in.byte() & 1 ? modbus::kReadInputRegisters : modbus::kReadHoldingRegisters;
  const std::uint16_t count = static_cast<std::uint16_t>(in.byte() % 126);
  const std::uint8_t shape = in.byte();
  const auto frame = in.rest();
  (void)modbus::decode_read_request(frame);
  auto regs = modbus::decode_read_response(frame, address, function, count);
  if (regs && !regs->empty()) {
    modbus::ValueField f;
    f.type = static_cast<modbus::ValueType>(shape % 5);
    f.order = static_cast<modbus::WordOrder>((shape >> 3) % 4);
    f.scale = 0.001;
    (void)modbus::decode_field(f, *regs);
    modbus::RegisterMap map;
    map.x = f;
    map.y = f;
    map.y.register_offset = static_cast<std::uint16_t>(regs->size() / 2);
    (void)modbus::decode_axes(map, 0, *regs);
  }
  return 0;
}
