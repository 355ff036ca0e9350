// SPDX-License-Identifier: Apache-2.0
// libFuzzer target: plumbd's socket request parser and calibration-document reader
// (daemon/include/plumb/daemon/protocol.hpp).
#include <cstdint>
#include <string>
#include <string_view>

#include "plumb/daemon/protocol.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view line(reinterpret_cast<const char*>(data), size);
  std::string id = "null";
  auto r = plumb::daemon::protocol::parse_request(line, 1'800'000'000'000'000'000, &id);
  if (r) {
    (void)plumb::daemon::protocol::ok_reply(r->id_json, "{}");
  } else {
    (void)plumb::daemon::protocol::error_reply(id, r.error().code, r.error().message);
  }
  (void)plumb::daemon::protocol::calibration_from_document(line, "s", "");
  return 0;
}
