// SPDX-License-Identifier: Apache-2.0
// libFuzzer target: CANopen CiA 410 decoders (SDO, TPDO1, heartbeat, EMCY) and can_frame records.
#include <cstdint>

#include "fuzz_util.hpp"
#include "plumb/drivers/can_cia410.hpp"

using namespace plumb::drivers;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  plumb::fuzz::Input in(data, size);
  (void)from_record(std::span(data, size));
  const std::uint8_t node = in.byte() & 0x7F;
  const std::uint16_t index = in.u16();
  const std::uint8_t sub = in.byte();
  const std::uint16_t resolution = in.u16();
  const CanFrame f = in.frame();
  (void)canopen::decode_sdo_reply(f, node, index, sub);
  auto s = canopen::decode_tpdo1(f, node, resolution);
  if (s) (void)canopen::encode_tpdo1(node, resolution, *s);
  (void)canopen::decode_heartbeat(f, node);
  (void)canopen::decode_emcy(f, node);
  (void)canopen::split_cob_id(f.id);
  auto rec = to_record(f);
  auto back = from_record(rec);
  if (!back || !(*back == f)) __builtin_trap();  // the record layout must round-trip
  return 0;
}
