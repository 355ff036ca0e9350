// SPDX-License-Identifier: Apache-2.0
// Request, reply and stream lines (framing.hpp, docs/protocol.md "Framing").
#include "plumb/protocol/framing.hpp"

#include <fmt/format.h>

#include <nlohmann/json.hpp>

namespace plumb::protocol {

using json = nlohmann::json;

std::string request_line(std::string_view id_json, Method method, std::string_view params_json) {
  return fmt::format("{{\"v\":{},\"id\":{},\"method\":\"{}\",\"params\":{}}}", kProtocolVersion,
                     id_json, to_string(method), params_json);
}

std::string ok_reply(const std::string& id_json, const std::string& result_json) {
  return fmt::format("{{\"v\":{},\"id\":{},\"ok\":true,\"result\":{}}}\n", kProtocolVersion,
                     id_json, result_json);
}

std::string error_reply(const std::string& id_json, ErrorCode code, std::string_view message) {
  json e;
  e["code"] = static_cast<int>(code);
  e["name"] = to_string(code);
  e["message"] = std::string(message);
  return fmt::format("{{\"v\":{},\"id\":{},\"ok\":false,\"error\":{}}}\n", kProtocolVersion,
                     id_json, e.dump(-1, ' ', false, json::error_handler_t::replace));
}

std::string stream_line(const std::string& id_json, const std::string& event,
                        const std::string& payload_json) {
  return fmt::format("{{\"v\":{},\"id\":{},\"event\":\"{}\",\"{}\":{}}}\n", kProtocolVersion,
                     id_json, event, event, payload_json);
}

}  // namespace plumb::protocol
