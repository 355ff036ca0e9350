// SPDX-License-Identifier: Apache-2.0
// Method names and their access, error code names (vocabulary.hpp, docs/protocol.md).
#include "plumb/protocol/vocabulary.hpp"

#include <array>

#include "plumb/enum_names.hpp"

namespace plumb::protocol {
namespace {

struct MethodName {
  Method method;
  const char* name;
  Access access;
};
constexpr std::array<MethodName, 26> kMethods{{
    {Method::status, "status", Access::read},
    {Method::sensors, "sensors", Access::read},
    {Method::latest, "latest", Access::read},
    {Method::history, "history", Access::read},
    {Method::events, "events", Access::read},
    {Method::tower, "tower", Access::read},
    {Method::calib_show, "calib.show", Access::read},
    {Method::calib_history, "calib.history", Access::read},
    {Method::calib_apply, "calib.apply", Access::change},
    {Method::calib_rollback, "calib.rollback", Access::change},
    {Method::reload, "reload", Access::change},
    {Method::watch, "watch", Access::read},
    {Method::calib_session_start, "calib.session.start", Access::change},
    {Method::calib_session_mark, "calib.session.mark", Access::change},
    {Method::calib_session_stop, "calib.session.stop", Access::change},
    {Method::calib_session_upload, "calib.session.upload", Access::change},
    {Method::calib_session_add, "calib.session.add", Access::change},
    {Method::calib_session_show, "calib.session.show", Access::read},
    {Method::calib_session_list, "calib.session.list", Access::read},
    {Method::calib_solve, "calib.solve", Access::read},
    {Method::calib_reprocess_status, "calib.reprocess.status", Access::read},
    {Method::tower_set_reference, "tower.set_reference", Access::change},
    {Method::tower_history, "tower.history", Access::read},
    {Method::alarms, "alarms", Access::read},
    {Method::alarms_ack, "alarms.ack", Access::change},
    {Method::export_samples, "export", Access::read},
}};

constexpr EnumName<ErrorCode> kErrorCodeNames[] = {
    {ErrorCode::parse_error, "parse_error"},
    {ErrorCode::invalid_request, "invalid_request"},
    {ErrorCode::unknown_method, "unknown_method"},
    {ErrorCode::invalid_params, "invalid_params"},
    {ErrorCode::request_too_large, "request_too_large"},
    {ErrorCode::permission_denied, "permission_denied"},
    {ErrorCode::not_found, "not_found"},
    {ErrorCode::storage_error, "storage_error"},
    {ErrorCode::calibration_rejected, "calibration_rejected"},
    {ErrorCode::too_many_clients, "too_many_clients"},
    {ErrorCode::internal, "internal"},
    {ErrorCode::unsupported_version, "unsupported_version"},
    {ErrorCode::unavailable, "unavailable"},
    {ErrorCode::busy, "busy"},
    {ErrorCode::storage_timeout, "storage_timeout"},
    {ErrorCode::session_rejected, "session_rejected"},
    {ErrorCode::upload_mismatch, "upload_mismatch"},
};

}  // namespace

const char* to_string(ErrorCode code) noexcept { return name_of(kErrorCodeNames, code, "unknown"); }

const char* to_string(Method m) noexcept {
  for (const auto& e : kMethods) {
    if (e.method == m) return e.name;
  }
  return "?";
}

std::optional<Method> method_from_string(std::string_view name) noexcept {
  for (const auto& e : kMethods) {
    if (name == e.name) return e.method;
  }
  return std::nullopt;
}

Access access_of(Method m) noexcept {
  for (const auto& e : kMethods) {
    if (e.method == m) return e.access;
  }
  return Access::change;
}

std::optional<ErrorCode> error_code_from_int(std::int64_t code) noexcept {
  if (code < static_cast<int>(ErrorCode::parse_error) ||
      code > static_cast<int>(ErrorCode::upload_mismatch)) {
    return std::nullopt;
  }
  return static_cast<ErrorCode>(code);
}

std::string method_names() {
  std::string names;
  for (const auto& e : kMethods) {
    names += names.empty() ? "" : ", ";
    names += e.name;
  }
  return names;
}

const char* to_string(HistoryValues v) noexcept {
  return v == HistoryValues::raw ? "raw" : "corrected";
}

}  // namespace plumb::protocol
