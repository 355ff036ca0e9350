// SPDX-License-Identifier: Apache-2.0
// libFuzzer target: the socket protocol's request parser and calibration-document reader
// (protocol/include/plumb/protocol/request.hpp, calibration_document.hpp).
#include <cstdint>
#include <string>
#include <string_view>

#include "plumb/protocol/protocol.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view line(reinterpret_cast<const char*>(data), size);
  std::string id = "null";
  auto r = plumb::protocol::parse_request(line, 1'800'000'000'000'000'000, &id);
  if (r) {
    (void)plumb::protocol::ok_reply(r->id_json, "{}");
  } else {
    (void)plumb::protocol::error_reply(id, r.error().code, r.error().message);
  }
  (void)plumb::protocol::calibration_from_document(line, "s", "");
  return 0;
}
