// SPDX-License-Identifier: Apache-2.0
// Request lines: the envelope (id, v, method, params) and the parameters of every method
// but the calibration ones (request_calib.cpp); request.hpp, docs/protocol.md.
#include "plumb/protocol/request.hpp"

#include <fmt/format.h>

#include <optional>
#include <utility>

#include "params.hpp"
#include "plumb/time.hpp"

namespace plumb::protocol {

using namespace detail;

Result<Request, ProtocolError> parse_request(std::string_view line, std::int64_t now_utc_ns,
                                             std::string* id_json) {
  if (line.size() > kMaxRequestBytes) {
    return perr(ErrorCode::request_too_large,
                fmt::format("request longer than {} bytes", kMaxRequestBytes));
  }
  json j = json::parse(line.begin(), line.end(), nullptr, false);
  if (j.is_discarded()) return perr(ErrorCode::parse_error, "the request is not valid JSON");
  if (!j.is_object()) return perr(ErrorCode::invalid_request, "a request is a JSON object");
  Request r;
  if (const auto id = j.find("id"); id != j.end()) {
    if (!id->is_string() && !id->is_number_integer() && !id->is_null()) {
      return perr(ErrorCode::invalid_request, "'id' must be a string, an integer or null");
    }
    r.id_json = id->dump();
    if (id_json != nullptr) *id_json = r.id_json;
  }
  if (const auto v = j.find("v"); v != j.end()) {
    if (!v->is_number_integer() || v->get<std::int64_t>() != kProtocolVersion) {
      return perr(ErrorCode::unsupported_version,
                  fmt::format("this daemon speaks protocol version {}", kProtocolVersion));
    }
  }
  const auto m = j.find("method");
  if (m == j.end() || !m->is_string()) {
    return perr(ErrorCode::invalid_request, "'method' (a string) is required");
  }
  const auto method = method_from_string(m->get_ref<const std::string&>());
  if (!method) {
    return perr(ErrorCode::unknown_method,
                fmt::format("unknown method '{}' (known: {})",
                            m->get_ref<const std::string&>().substr(0, 64), method_names()));
  }
  r.method = *method;
  static const json kEmpty = json::object();
  const auto pit = j.find("params");
  if (pit != j.end() && !pit->is_object() && !pit->is_null()) {
    return perr(ErrorCode::invalid_request, "'params' must be an object");
  }
  const json& p = (pit == j.end() || pit->is_null()) ? kEmpty : *pit;

  auto check = [](const auto& res) -> std::optional<ProtocolError> {
    if (!res) return res.error();
    return std::nullopt;
  };
#define PLUMB_TRY_PARAM(expr) \
  if (auto e_ = check(expr)) return unexpected(std::move(*e_))

  switch (r.method) {
    case Method::status:
    case Method::sensors:
    case Method::reload:
    case Method::alarms:
      break;
    case Method::alarms_ack: {
      // docs/alarms.md "Acknowledging": who acknowledged comes from the peer, why from here.
      PLUMB_TRY_PARAM(bounded_string(p, "id", 64, r.alarm_id));
      PLUMB_TRY_PARAM(bounded_string(p, "reason", 1000, r.reason));
      if (r.alarm_id.empty())
        return perr(ErrorCode::invalid_params, "'id' (the alarm) is required");
      if (r.reason.empty()) {
        return perr(ErrorCode::invalid_params, "'reason' is required: say why it is acknowledged");
      }
      break;
    }
    case Method::tower:
      PLUMB_TRY_PARAM(since_param(p, r));
      break;
    case Method::tower_history: {
      PLUMB_TRY_PARAM(span_params(p, now_utc_ns, r));
      PLUMB_TRY_PARAM(since_param(p, r));
      if (!r.since_utc_ns) r.since_reference = true;  // the default: the stored reference
      break;
    }
    case Method::tower_set_reference: {
      std::int64_t at = 0;
      auto got = opt_int(p, "utc_ns", 0, kMaxTimeNs, at);
      PLUMB_TRY_PARAM(got);
      if (*got) {
        if (at > now_utc_ns) {
          return perr(ErrorCode::invalid_params,
                      fmt::format("'utc_ns' {} is in the future: a reference epoch must have "
                                  "stored tower values",
                                  iso(at)));
        }
        r.at_utc_ns = at;
      }
      break;
    }
    case Method::latest:
    case Method::watch:
    case Method::calib_show:
    case Method::calib_history:
      PLUMB_TRY_PARAM(sensor_param(p, false, r.sensor));
      break;
    case Method::history: {
      PLUMB_TRY_PARAM(sensor_param(p, true, r.sensor));
      PLUMB_TRY_PARAM(span_params(p, now_utc_ns, r));
      std::string values;
      PLUMB_TRY_PARAM(opt_string(p, "values", values));
      if (values == "raw") {
        r.values = HistoryValues::raw;
      } else if (values.empty() || values == "corrected") {
        r.values = HistoryValues::corrected;
      } else {
        return perr(ErrorCode::invalid_params, "'values' must be \"raw\" or \"corrected\"");
      }
      break;
    }
    case Method::export_samples: {
      PLUMB_TRY_PARAM(sensor_param(p, true, r.sensor));
      PLUMB_TRY_PARAM(span_params(p, now_utc_ns, r));
      r.limit = kDefaultExportPage;
      PLUMB_TRY_PARAM(opt_int(p, "limit", 1, kMaxExportPage, r.limit));
      if (const auto a = p.find("after_utc_ns"); a != p.end() && !a->is_null()) {
        std::int64_t after = 0;
        PLUMB_TRY_PARAM(opt_int(p, "after_utc_ns", 0, kMaxTimeNs, after));
        r.after_utc_ns = after;
      }
      break;
    }
    case Method::events: {
      PLUMB_TRY_PARAM(sensor_param(p, false, r.sensor));
      r.from_utc_ns = 0;
      r.to_utc_ns = now_utc_ns + 86'400 * kNsPerS;
      PLUMB_TRY_PARAM(opt_int(p, "from_utc_ns", 0, kMaxTimeNs, r.from_utc_ns));
      PLUMB_TRY_PARAM(opt_int(p, "to_utc_ns", 0, kMaxTimeNs, r.to_utc_ns));
      PLUMB_TRY_PARAM(opt_int(p, "limit", 1, kMaxEvents, r.limit));
      if (const auto k = p.find("kinds"); k != p.end() && !k->is_null()) {
        if (!k->is_array()) return perr(ErrorCode::invalid_params, "'kinds' must be a list");
        for (const auto& e : *k) {
          if (!e.is_string()) {
            return perr(ErrorCode::invalid_params,
                        fmt::format("'kinds' holds {}, not a kind name; valid kinds: {}", e.dump(),
                                    event_kind_list()));
          }
          if (!storage::event_kind_from_string(e.get<std::string>())) {
            return perr(ErrorCode::invalid_params,
                        fmt::format("unknown event kind '{}'; valid kinds: {}",
                                    e.get<std::string>(), event_kind_list()));
          }
          r.kinds.push_back(e.get<std::string>());
        }
      }
      break;
    }
    case Method::calib_apply:
    case Method::calib_rollback:
    case Method::calib_session_start:
    case Method::calib_session_mark:
    case Method::calib_session_stop:
    case Method::calib_session_upload:
    case Method::calib_session_add:
    case Method::calib_session_show:
    case Method::calib_session_list:
    case Method::calib_solve:
    case Method::calib_reprocess_status:
      PLUMB_TRY_PARAM(calib_params(p, r));
      break;
  }
#undef PLUMB_TRY_PARAM
  return r;
}

}  // namespace plumb::protocol
