// SPDX-License-Identifier: Apache-2.0
// The parameter readers that parse_request's methods share (request.cpp, request_calib.cpp):
// each reads one optional parameter of a given JSON type and range, and a present value of
// the wrong type or out of range is an invalid_params error naming the parameter.
#pragma once

#include <cstddef>
#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "plumb/protocol/request.hpp"

namespace plumb::protocol::detail {

using json = nlohmann::json;

inline Unexpected<ProtocolError> perr(ErrorCode code, std::string message) {
  return unexpected(ProtocolError{code, std::move(message)});
}

// A time parameter's upper bound: far beyond any real time, and no overflow when two are
// added or subtracted.
inline constexpr std::int64_t kMaxTimeNs = std::numeric_limits<std::int64_t>::max() / 2;

// Every event kind, "a, b, c" (storage::EventKind in order).
std::string event_kind_list();
// "2026-12-12T21:30:00.123Z" (plumb/time_text.hpp), for messages.
std::string iso(std::int64_t utc_ns);

// Each returns true when the parameter was given (and stored in out), false when absent.
Result<bool, ProtocolError> opt_string(const json& params, const char* key, std::string& out);
Result<bool, ProtocolError> opt_int(const json& params, const char* key, std::int64_t lo,
                                    std::int64_t hi, std::int64_t& out);
// "sensor": 1-128 characters of letters, digits, '-', '_', '.'.
Result<bool, ProtocolError> sensor_param(const json& params, bool required, std::string& out);
// history / tower.history / export: the span [from_utc_ns, to_utc_ns) (default: the last
// day) and the number of points.
Result<bool, ProtocolError> span_params(const json& params, std::int64_t now_utc_ns, Request& r);
// tower / tower.history "since": a utc_ns, or the string "reference".
Result<bool, ProtocolError> since_param(const json& params, Request& r);
Result<bool, ProtocolError> session_param(const json& params, bool required, std::int64_t& out);
Result<bool, ProtocolError> sessions_param(const json& params, std::vector<std::int64_t>& out);
Result<bool, ProtocolError> bounded_string(const json& params, const char* key, std::size_t max,
                                           std::string& out);

// The parameters of the calib.* methods except calib.show and calib.history
// (request_calib.cpp).
Result<bool, ProtocolError> calib_params(const json& params, Request& r);

}  // namespace plumb::protocol::detail
