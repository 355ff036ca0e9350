// SPDX-License-Identifier: Apache-2.0
// The shared parameter readers of parse_request (params.hpp).
#include "params.hpp"

#include <fmt/format.h>

#include <limits>

#include "plumb/time.hpp"
#include "plumb/time_text.hpp"

namespace plumb::protocol::detail {

// Every event kind, "a, b, c" (storage::EventKind in order; its list ends where
// event_kind_from_string stops recognising the names).
std::string event_kind_list() {
  std::string out;
  for (int i = 0; i <= 255; ++i) {
    const auto k = static_cast<storage::EventKind>(i);
    const auto back = storage::event_kind_from_string(storage::to_string(k));
    if (!back || *back != k) break;
    out += out.empty() ? "" : ", ";
    out += storage::to_string(k);
  }
  return out;
}

// Reads an optional parameter of a given JSON type; a present value of the wrong type is an
// error naming the parameter.
Result<bool, ProtocolError> opt_string(const json& params, const char* key, std::string& out) {
  const auto it = params.find(key);
  if (it == params.end() || it->is_null()) return false;
  if (!it->is_string())
    return perr(ErrorCode::invalid_params, fmt::format("'{}' must be a string", key));
  out = it->get<std::string>();
  return true;
}

Result<bool, ProtocolError> opt_int(const json& params, const char* key, std::int64_t lo,
                                    std::int64_t hi, std::int64_t& out) {
  const auto it = params.find(key);
  if (it == params.end() || it->is_null()) return false;
  if (!it->is_number_integer()) {
    return perr(ErrorCode::invalid_params, fmt::format("'{}' must be an integer", key));
  }
  std::int64_t v = 0;
  if (it->is_number_unsigned()) {
    const auto u = it->get<std::uint64_t>();
    if (u > static_cast<std::uint64_t>(hi)) {
      return perr(ErrorCode::invalid_params, fmt::format("'{}' must be in [{}, {}]", key, lo, hi));
    }
    v = static_cast<std::int64_t>(u);
  } else {
    v = it->get<std::int64_t>();
  }
  if (v < lo || v > hi) {
    return perr(ErrorCode::invalid_params, fmt::format("'{}' must be in [{}, {}]", key, lo, hi));
  }
  out = v;
  return true;
}

namespace {

bool valid_sensor_id(const std::string& s) {
  if (s.empty() || s.size() > 128) return false;
  for (char c : s) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '-' || c == '_' || c == '.';
    if (!ok) return false;
  }
  return true;
}

}  // namespace

Result<bool, ProtocolError> sensor_param(const json& params, bool required, std::string& out) {
  auto got = opt_string(params, "sensor", out);
  if (!got) return got;
  if (!*got) {
    if (required) return perr(ErrorCode::invalid_params, "'sensor' is required");
    return false;
  }
  if (!valid_sensor_id(out)) {
    return perr(ErrorCode::invalid_params,
                "'sensor' must be 1-128 characters of letters, digits, '-', '_', '.'");
  }
  return true;
}

std::string iso(std::int64_t utc_ns) { return format_rfc3339_utc_ms(utc_ns); }

// history / tower.history: the span [from_utc_ns, to_utc_ns) (default: the last day) and
// the number of points.
Result<bool, ProtocolError> span_params(const json& params, std::int64_t now_utc_ns, Request& r) {
  r.to_utc_ns = now_utc_ns;
  r.from_utc_ns = now_utc_ns - 86'400 * kNsPerS;
  if (auto e = opt_int(params, "from_utc_ns", 0, kMaxTimeNs, r.from_utc_ns); !e) return e;
  if (auto e = opt_int(params, "to_utc_ns", 0, kMaxTimeNs, r.to_utc_ns); !e) return e;
  if (r.to_utc_ns <= r.from_utc_ns) {
    return perr(ErrorCode::invalid_params, "'to_utc_ns' must be after 'from_utc_ns'");
  }
  return opt_int(params, "points", 1, kMaxHistoryPoints, r.points);
}

// tower / tower.history "since": a utc_ns, or the string "reference".
Result<bool, ProtocolError> since_param(const json& params, Request& r) {
  const auto it = params.find("since");
  if (it == params.end() || it->is_null()) return false;
  if (it->is_string() && it->get<std::string>() == "reference") {
    r.since_reference = true;
    return true;
  }
  std::int64_t t = 0;
  auto got = opt_int(params, "since", 0, kMaxTimeNs, t);
  if (!got) {
    return perr(ErrorCode::invalid_params, "'since' must be a time (utc_ns) or \"reference\"");
  }
  r.since_utc_ns = t;
  return true;
}

Result<bool, ProtocolError> session_param(const json& params, bool required, std::int64_t& out) {
  auto got = opt_int(params, "session", 1, std::numeric_limits<std::int64_t>::max(), out);
  if (!got) return got;
  if (!*got && required) return perr(ErrorCode::invalid_params, "'session' (an id) is required");
  return got;
}

Result<bool, ProtocolError> sessions_param(const json& params, std::vector<std::int64_t>& out) {
  const auto it = params.find("sessions");
  if (it == params.end() || it->is_null()) return false;
  if (!it->is_array() || it->size() > 1000)
    return perr(ErrorCode::invalid_params, "'sessions' must be a list of session ids");
  for (const auto& e : *it) {
    if (!e.is_number_integer() || e.get<std::int64_t>() < 1)
      return perr(ErrorCode::invalid_params, "'sessions' must be a list of session ids");
    out.push_back(e.get<std::int64_t>());
  }
  return true;
}

Result<bool, ProtocolError> bounded_string(const json& params, const char* key, std::size_t max,
                                           std::string& out) {
  auto got = opt_string(params, key, out);
  if (!got) return got;
  if (out.size() > max)
    return perr(ErrorCode::invalid_params, fmt::format("'{}' is longer than {} bytes", key, max));
  return got;
}

}  // namespace plumb::protocol::detail
