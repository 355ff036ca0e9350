// SPDX-License-Identifier: Apache-2.0
// libFuzzer target: candump -l lines and capture files; a parsed line must round-trip.
#include <cstdint>
#include <string_view>

#include "plumb/drivers/can_candump.hpp"

using namespace plumb::drivers;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  (void)candump::parse(text, "fuzz");
  auto l = candump::parse_line(text);
  if (l) {
    auto again = candump::parse_line(candump::format_line(*l));
    if (!again || !(again->frame == l->frame) || again->utc_ns != l->utc_ns ||
        again->interface != l->interface)
      __builtin_trap();
  }
  return 0;
}
