// SPDX-License-Identifier: Apache-2.0
// Internal to plumbd's request answers: the JSON reply lines of the socket protocol
// (docs/protocol.md "Replies"), shared by the loop side and the worker side.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "plumb/protocol/protocol.hpp"
#include "plumb/storage/reader.hpp"

namespace plumb::daemon::reply {

using json = nlohmann::json;
using protocol::ErrorCode;

// Compact JSON; invalid UTF-8 in stored text is replaced, never thrown on.
inline std::string dump(const json& j) {
  return j.dump(-1, ' ', false, json::error_handler_t::replace);
}
// A UTC time as printed in replies (RFC 3339 with milliseconds and Z).
inline json iso(std::int64_t utc_ns) { return storage::format_utc_ns(utc_ns); }

inline std::string err(const protocol::Request& r, ErrorCode code, std::string_view message) {
  return protocol::error_reply(r.id_json, code, message);
}
inline std::string ok(const protocol::Request& r, const json& result) {
  return protocol::ok_reply(r.id_json, dump(result));
}

}  // namespace plumb::daemon::reply
