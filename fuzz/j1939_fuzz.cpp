// SPDX-License-Identifier: Apache-2.0
// libFuzzer target: J1939 identifiers, SSI / SSI2 decoding and the averager.
#include <cmath>
#include <cstdint>

#include "fuzz_util.hpp"
#include "plumb/drivers/can_j1939.hpp"

using namespace plumb::drivers;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  plumb::fuzz::Input in(data, size);
  const std::uint8_t source = in.byte();
  j1939::Averager avg;
  while (in.rest().size() >= 5) {
    const CanFrame f = in.frame();
    const auto id = j1939::parse_id(f.id & kCanExtIdMask);
    if (j1939::encode_id(id) != (f.id & kCanExtIdMask)) __builtin_trap();  // must round-trip
    for (auto r : {j1939::decode_ssi(f, source), j1939::decode_ssi2(f, source)}) {
      if (!r) continue;
      if (!std::isfinite(r->pitch_deg) || !std::isfinite(r->roll_deg)) __builtin_trap();
      avg.add(r->pitch_deg, r->roll_deg);
    }
  }
  if (avg.count() > 0 && (!std::isfinite(avg.stddev_x()) || avg.stddev_x() < 0.0)) __builtin_trap();
  return 0;
}
