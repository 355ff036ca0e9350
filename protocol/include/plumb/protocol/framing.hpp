// SPDX-License-Identifier: Apache-2.0
// The lines of plumbd's socket protocol (docs/protocol.md "Framing"): one JSON object per
// line ('\n'), requests and replies alike, every one with "v": kProtocolVersion. plumbctl
// writes request lines with request_line; plumbd writes replies and stream lines with the
// others. Each returned line ends with '\n' except request_line's (the client's send_line
// appends it).
#pragma once

#include <string>
#include <string_view>

#include "plumb/protocol/vocabulary.hpp"

namespace plumb::protocol {

// {"v":1,"id":<id_json>,"method":"<name>","params":<params_json>}. id_json and params_json
// are JSON text (params an object).
std::string request_line(std::string_view id_json, Method method, std::string_view params_json);

// Reply lines. result_json must be a JSON object or value.
std::string ok_reply(const std::string& id_json, const std::string& result_json);
std::string error_reply(const std::string& id_json, ErrorCode code, std::string_view message);
// One streamed line: {"v":1,"id":...,"event":"reading","reading":{...}} (watch).
std::string stream_line(const std::string& id_json, const std::string& event,
                        const std::string& payload_json);

}  // namespace plumb::protocol
