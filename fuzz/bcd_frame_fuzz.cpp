// SPDX-License-Identifier: Apache-2.0
// libFuzzer target: Bewis/RION BCD frames, read-XY replies and packed BCD fields.
#include <cstdint>
#include <string_view>

#include "fuzz_util.hpp"
#include "plumb/drivers/bcd_codec.hpp"

using namespace plumb::drivers;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  plumb::fuzz::Input in(data, size);
  const std::uint8_t sel = in.byte();
  bcd::Framing fr;
  fr.header = sel & 1 ? bcd::kHeaderRion : bcd::kHeaderBewis;
  const std::size_t widths[] = {1, 2, 4, 1};
  fr.address_width = widths[(sel >> 1) & 3];
  fr.address_order = sel & 8 ? bcd::AddressOrder::little_endian : bcd::AddressOrder::big_endian;
  const std::uint32_t address = in.u32();
  const auto bytes = in.rest();
  (void)bcd::decode_frame(fr, bytes);
  (void)bcd::announced_length(bytes);
  // The layouts of docs/devices.md §2: 3-byte, 4-byte and temperature forms.
  static const auto l3 = *bcd::parse_layout("x:3:2,y:3:2,skip:3");
  static const auto l4 = *bcd::parse_layout("x:4:4,y:4:4,skip:4");
  static const auto lt = *bcd::parse_layout("x:3:2,y:3:2,t:3:3");
  const bcd::ReplyLayout* layouts[] = {&l3, &l4, &lt, &l3};
  (void)bcd::decode_read_xy_reply(fr, *layouts[(sel >> 4) & 3], address, bytes);
  if (bytes.size() <= 8) (void)bcd::decode_bcd(bytes, (sel >> 6) + 1);
  (void)bcd::parse_layout(
      std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
  return 0;
}
