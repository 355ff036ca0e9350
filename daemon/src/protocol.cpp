// SPDX-License-Identifier: Apache-2.0
// plumbd's socket protocol: request parsing/validation and reply framing (protocol.hpp).
#include "plumb/daemon/protocol.hpp"

#include <fmt/format.h>

#include <array>
#include <cmath>
#include <limits>
#include <tuple>
#include <nlohmann/json.hpp>
#include <utility>

#include "plumb/digest.hpp"
#include "plumb/storage/reader.hpp"

namespace plumb::daemon::protocol {
namespace {

using json = nlohmann::json;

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

Unexpected<ProtocolError> perr(ErrorCode code, std::string message) {
  return unexpected(ProtocolError{code, std::move(message)});
}

// Reads an optional parameter of a given JSON type; a present value of the wrong type is an
// error naming the parameter.
Result<bool, ProtocolError> opt_string(const json& params, const char* key, std::string& out) {
  const auto it = params.find(key);
  if (it == params.end() || it->is_null()) return false;
  if (!it->is_string()) return perr(ErrorCode::invalid_params, fmt::format("'{}' must be a string", key));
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

bool valid_sensor_id(const std::string& s) {
  if (s.empty() || s.size() > 128) return false;
  for (char c : s) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '-' || c == '_' || c == '.';
    if (!ok) return false;
  }
  return true;
}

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

Result<double, ProtocolError> finite_number(const json& j, const std::string& what) {
  if (!j.is_number()) return perr(ErrorCode::calibration_rejected, what + " must be a number");
  const double v = j.get<double>();
  if (!std::isfinite(v)) return perr(ErrorCode::calibration_rejected, what + " is not finite");
  return v;
}

Result<storage::Calibration, ProtocolError> from_solve_report(const json& doc,
                                                              const std::string& sensor_id,
                                                              std::string model) {
  if (model.empty()) {
    const auto it = doc.find("recommended");
    if (it == doc.end() || !it->is_string()) {
      return perr(ErrorCode::calibration_rejected, "calib solve document without 'recommended'");
    }
    model = it->get<std::string>();
  }
  storage::Calibration c;
  c.sensor_id = sensor_id;
  c.model = model;
  json prov;
  prov["source"] = "plumbctl calib solve --json";
  if (const auto f = doc.find("file"); f != doc.end() && f->is_string()) prov["file"] = *f;
  if (const auto n = doc.find("sessions"); n != doc.end() && n->is_number_integer()) {
    prov["sessions"] = *n;
  }
  if (model == "additive") {
    const auto add = doc.find("additive");
    if (add == doc.end() || !add->is_object()) {
      return perr(ErrorCode::calibration_rejected, "calib solve document without 'additive'");
    }
    for (const auto& [axis, name] : {std::pair{"pitch", "pitch_correction_deg"},
                                     std::pair{"roll", "roll_correction_deg"}}) {
      const auto a = add->find(axis);
      if (a == add->end() || !a->is_object() || !a->contains("mean_deg")) {
        return perr(ErrorCode::calibration_rejected,
                    fmt::format("calib solve document: additive.{}.mean_deg missing", axis));
      }
      auto v = finite_number((*a)["mean_deg"], fmt::format("additive.{}.mean_deg", axis));
      if (!v) return unexpected(std::move(v).error());
      double se = 0.0;
      if (const auto s = a->find("se_deg"); s != a->end() && s->is_number()) se = s->get<double>();
      c.parameters.push_back({name, *v, std::isfinite(se) ? se : 0.0});
    }
  } else if (model == "mounting") {
    const auto m = doc.find("mounting");
    if (m == doc.end() || !m->is_object()) {
      return perr(ErrorCode::calibration_rejected, "calib solve document without 'mounting'");
    }
    const auto est = m->find("yaw_estimable");
    if (est == m->end() || !est->is_boolean() || !est->get<bool>()) {
      return perr(ErrorCode::calibration_rejected,
                  "the mounting model needs an estimable yaw (the document says it is not); "
                  "apply the additive model instead");
    }
    for (const auto& [key, se_key, name] :
         {std::tuple{"yaw_deg", "yaw_se_deg", "yaw_deg"},
          std::tuple{"offset_x_deg", "offset_pitch_se_deg", "offset_x_deg"},
          std::tuple{"offset_y_deg", "offset_roll_se_deg", "offset_y_deg"}}) {
      const auto v = m->find(key);
      if (v == m->end()) {
        return perr(ErrorCode::calibration_rejected,
                    fmt::format("calib solve document: mounting.{} missing", key));
      }
      auto x = finite_number(*v, fmt::format("mounting.{}", key));
      if (!x) return unexpected(std::move(x).error());
      double se = 0.0;
      if (const auto s = m->find(se_key); s != m->end() && s->is_number()) se = s->get<double>();
      c.parameters.push_back({name, *x, std::isfinite(se) ? se : 0.0});
    }
  } else {
    return perr(ErrorCode::calibration_rejected,
                fmt::format("unknown model '{}' (additive or mounting)", model));
  }
  c.provenance_json = prov.dump();
  return c;
}

Result<storage::Calibration, ProtocolError> from_exported(const json& doc,
                                                          const std::string& sensor_id,
                                                          const std::string& model) {
  storage::Calibration c;
  c.sensor_id = sensor_id;
  const auto m = doc.find("model");
  if (m == doc.end() || !m->is_string()) {
    return perr(ErrorCode::calibration_rejected, "calibration without 'model'");
  }
  c.model = m->get<std::string>();
  if (!model.empty() && model != c.model) {
    return perr(ErrorCode::calibration_rejected,
                fmt::format("the document is a {} calibration, not {}", c.model, model));
  }
  // find, not operator[]: on a const json a missing key is undefined behaviour.
  const auto pit = doc.find("parameters");
  if (pit == doc.end()) {
    return perr(ErrorCode::calibration_rejected, "calibration without 'parameters'");
  }
  const json& ps = *pit;
  if (ps.is_array()) {
    for (const auto& p : ps) {
      if (!p.is_object() || !p.contains("name") || !p["name"].is_string() || !p.contains("value")) {
        return perr(ErrorCode::calibration_rejected,
                    "each parameter must be an object with 'name' and 'value'");
      }
      auto v = finite_number(p["value"], "parameter " + p["name"].get<std::string>());
      if (!v) return unexpected(std::move(v).error());
      double se = 0.0;
      if (const auto s = p.find("std_error"); s != p.end() && s->is_number()) se = s->get<double>();
      c.parameters.push_back({p["name"].get<std::string>(), *v, std::isfinite(se) ? se : 0.0});
    }
  } else if (ps.is_object()) {
    for (const auto& [name, value] : ps.items()) {
      auto v = finite_number(value, "parameter " + name);
      if (!v) return unexpected(std::move(v).error());
      c.parameters.push_back({name, *v, 0.0});
    }
  } else {
    return perr(ErrorCode::calibration_rejected, "'parameters' must be a list or an object");
  }
  json prov;
  prov["source"] = "exported calibration";
  if (const auto id = doc.find("id"); id != doc.end() && id->is_number_integer()) {
    prov["exported_id"] = *id;
  }
  if (const auto s = doc.find("sensor"); s != doc.end() && s->is_string()) prov["exported_sensor"] = *s;
  c.provenance_json = prov.dump();
  return c;
}

std::string iso(std::int64_t utc_ns) { return storage::format_utc_ns(utc_ns); }

// history / tower.history: the span [from_utc_ns, to_utc_ns) (default: the last day) and
// the number of points.
Result<bool, ProtocolError> span_params(const json& params, std::int64_t now_utc_ns,
                                        Request& r) {
  r.to_utc_ns = now_utc_ns;
  r.from_utc_ns = now_utc_ns - 86'400 * kNsPerS;
  constexpr std::int64_t kMaxNs = std::numeric_limits<std::int64_t>::max() / 2;
  if (auto e = opt_int(params, "from_utc_ns", 0, kMaxNs, r.from_utc_ns); !e) return e;
  if (auto e = opt_int(params, "to_utc_ns", 0, kMaxNs, r.to_utc_ns); !e) return e;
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
  auto got = opt_int(params, "since", 0, std::numeric_limits<std::int64_t>::max() / 2, t);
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

}  // namespace

const char* to_string(ErrorCode code) noexcept {
  switch (code) {
    case ErrorCode::parse_error: return "parse_error";
    case ErrorCode::invalid_request: return "invalid_request";
    case ErrorCode::unknown_method: return "unknown_method";
    case ErrorCode::invalid_params: return "invalid_params";
    case ErrorCode::request_too_large: return "request_too_large";
    case ErrorCode::permission_denied: return "permission_denied";
    case ErrorCode::not_found: return "not_found";
    case ErrorCode::storage_error: return "storage_error";
    case ErrorCode::calibration_rejected: return "calibration_rejected";
    case ErrorCode::too_many_clients: return "too_many_clients";
    case ErrorCode::internal: return "internal";
    case ErrorCode::unsupported_version: return "unsupported_version";
    case ErrorCode::unavailable: return "unavailable";
    case ErrorCode::busy: return "busy";
    case ErrorCode::storage_timeout: return "storage_timeout";
    case ErrorCode::session_rejected: return "session_rejected";
    case ErrorCode::upload_mismatch: return "upload_mismatch";
  }
  return "unknown";
}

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
    std::string names;
    for (const auto& e : kMethods) names += fmt::format("{}{}", names.empty() ? "" : ", ", e.name);
    return perr(ErrorCode::unknown_method,
                fmt::format("unknown method '{}' (known: {})",
                            m->get_ref<const std::string&>().substr(0, 64), names));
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
#define PLUMB_TRY_PARAM(expr)                               \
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
      if (r.alarm_id.empty()) return perr(ErrorCode::invalid_params, "'id' (the alarm) is required");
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
      constexpr std::int64_t kMaxNs = std::numeric_limits<std::int64_t>::max() / 2;
      std::int64_t at = 0;
      auto got = opt_int(p, "utc_ns", 0, kMaxNs, at);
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
      constexpr std::int64_t kMaxNs = std::numeric_limits<std::int64_t>::max() / 2;
      r.limit = kDefaultExportPage;
      PLUMB_TRY_PARAM(opt_int(p, "limit", 1, kMaxExportPage, r.limit));
      if (const auto a = p.find("after_utc_ns"); a != p.end() && !a->is_null()) {
        std::int64_t after = 0;
        PLUMB_TRY_PARAM(opt_int(p, "after_utc_ns", 0, kMaxNs, after));
        r.after_utc_ns = after;
      }
      break;
    }
    case Method::events: {
      PLUMB_TRY_PARAM(sensor_param(p, false, r.sensor));
      r.from_utc_ns = 0;
      r.to_utc_ns = now_utc_ns + 86'400 * kNsPerS;
      constexpr std::int64_t kMaxNs = std::numeric_limits<std::int64_t>::max() / 2;
      PLUMB_TRY_PARAM(opt_int(p, "from_utc_ns", 0, kMaxNs, r.from_utc_ns));
      PLUMB_TRY_PARAM(opt_int(p, "to_utc_ns", 0, kMaxNs, r.to_utc_ns));
      PLUMB_TRY_PARAM(opt_int(p, "limit", 1, kMaxEvents, r.limit));
      if (const auto k = p.find("kinds"); k != p.end() && !k->is_null()) {
        if (!k->is_array()) return perr(ErrorCode::invalid_params, "'kinds' must be a list");
        for (const auto& e : *k) {
          if (!e.is_string()) {
            return perr(ErrorCode::invalid_params,
                        fmt::format("'kinds' holds {}, not a kind name; valid kinds: {}",
                                    e.dump(), event_kind_list()));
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
    case Method::calib_apply: {
      PLUMB_TRY_PARAM(sensor_param(p, true, r.sensor));
      std::string model;
      PLUMB_TRY_PARAM(opt_string(p, "model", model));
      PLUMB_TRY_PARAM(opt_string(p, "reason", r.reason));
      PLUMB_TRY_PARAM(sessions_param(p, r.session_ids));
      if (const auto o = p.find("overrides"); o != p.end() && !o->is_null()) {
        if (!o->is_array()) return perr(ErrorCode::invalid_params, "'overrides' must be a list");
        for (const auto& e : *o) {
          if (!e.is_string() || e.get<std::string>().empty() || e.get<std::string>().size() > 64)
            return perr(ErrorCode::invalid_params, "'overrides' must be a list of gate names");
          r.overrides.push_back(e.get<std::string>());
        }
      }
      if (const auto f = p.find("reprocess_from_utc_ns"); f != p.end() && !f->is_null()) {
        std::int64_t from = 0;
        constexpr std::int64_t kMaxNs = std::numeric_limits<std::int64_t>::max() / 2;
        PLUMB_TRY_PARAM(opt_int(p, "reprocess_from_utc_ns", 0, kMaxNs, from));
        r.reprocess_from_utc_ns = from;
      }
      const auto d = p.find("document");
      if (!r.session_ids.empty()) {
        // The daemon solves from its own sessions (provenance names them): no document.
        if (d != p.end() && !d->is_null())
          return perr(ErrorCode::invalid_params, "give 'document' or 'sessions', not both");
        if (!model.empty() && model != "additive" && model != "mounting")
          return perr(ErrorCode::invalid_params, "'model' must be \"additive\" or \"mounting\"");
        r.calibration.sensor_id = r.sensor;
        r.calibration.model = model;
        break;
      }
      if (d == p.end() || !d->is_object()) {
        return perr(ErrorCode::invalid_params, "'document' (a JSON object) or 'sessions' is required");
      }
      auto c = calibration_from_document(d->dump(), r.sensor, model);
      if (!c) return unexpected(std::move(c).error());
      r.calibration = std::move(*c);
      break;
    }
    case Method::calib_session_start:
      PLUMB_TRY_PARAM(sensor_param(p, true, r.sensor));
      PLUMB_TRY_PARAM(bounded_string(p, "label", 256, r.label));
      break;
    case Method::calib_session_mark:
      PLUMB_TRY_PARAM(session_param(p, true, r.session_id));
      PLUMB_TRY_PARAM(bounded_string(p, "note", 256, r.label));
      break;
    case Method::calib_session_stop:
    case Method::calib_session_show:
      PLUMB_TRY_PARAM(session_param(p, true, r.session_id));
      break;
    case Method::calib_session_list:
    case Method::calib_reprocess_status:
      PLUMB_TRY_PARAM(sensor_param(p, false, r.sensor));
      break;
    case Method::calib_solve:
      PLUMB_TRY_PARAM(sensor_param(p, true, r.sensor));
      PLUMB_TRY_PARAM(sessions_param(p, r.session_ids));
      break;
    case Method::calib_session_upload: {
      PLUMB_TRY_PARAM(session_param(p, true, r.session_id));
      PLUMB_TRY_PARAM(bounded_string(p, "upload", 64, r.upload_id));
      PLUMB_TRY_PARAM(opt_int(p, "offset", 0, static_cast<std::int64_t>(kMaxSessionFileBytes),
                              r.offset));
      std::string b64;
      PLUMB_TRY_PARAM(opt_string(p, "data", b64));
      auto bytes = base64_decode(b64);
      if (!bytes) return perr(ErrorCode::invalid_params, "'data' must be base64 (RFC 4648)");
      if (bytes->size() > kMaxUploadChunkBytes) {
        return perr(ErrorCode::invalid_params,
                    fmt::format("a chunk is at most {} bytes", kMaxUploadChunkBytes));
      }
      r.data = std::move(*bytes);
      break;
    }
    case Method::calib_session_add: {
      PLUMB_TRY_PARAM(session_param(p, true, r.session_id));
      PLUMB_TRY_PARAM(bounded_string(p, "upload", 64, r.upload_id));
      if (r.upload_id.empty()) return perr(ErrorCode::invalid_params, "'upload' is required");
      PLUMB_TRY_PARAM(bounded_string(p, "name", 255, r.file_name));
      if (r.file_name.empty() || r.file_name.find('/') != std::string::npos)
        return perr(ErrorCode::invalid_params, "'name' (the file's name, no directory) is required");
      if (auto got = opt_int(p, "length", 0, static_cast<std::int64_t>(kMaxSessionFileBytes),
                             r.length);
          !got || !*got) {
        return perr(ErrorCode::invalid_params, "'length' (bytes of the file) is required");
      }
      PLUMB_TRY_PARAM(bounded_string(p, "sha256", 64, r.sha256));
      if (r.sha256.size() != 64) return perr(ErrorCode::invalid_params, "'sha256' (64 hex digits) is required");
      PLUMB_TRY_PARAM(opt_string(p, "format", r.format));
      if (!r.format.empty() && r.format != "gsi" && r.format != "csv")
        return perr(ErrorCode::invalid_params, "'format' must be \"gsi\" or \"csv\"");
      if (const auto l = p.find("layout"); l != p.end() && !l->is_null()) {
        // [{prism, n_m, e_m, u_m}] in the platform frame (conventions §3), as plumbctl
        // geodesy attitude --layout reads it.
        if (!l->is_array() || l->size() > 64)
          return perr(ErrorCode::invalid_params, "'layout' must be a list of at most 64 prisms");
        for (const auto& e : *l) {
          if (!e.is_object() || !e.contains("prism") || !e["prism"].is_string())
            return perr(ErrorCode::invalid_params, "'layout': each prism needs 'prism' (a name)");
          model::LayoutPoint lp;
          lp.prism = e["prism"].get<std::string>();
          const char* const axes[3] = {"n_m", "e_m", "u_m"};
          for (std::size_t k = 0; k < 3; ++k) {
            const auto v = e.find(axes[k]);
            if (v == e.end() || !v->is_number() || !std::isfinite(v->get<double>()))
              return perr(ErrorCode::invalid_params,
                          fmt::format("'layout': prism {} needs a number '{}'", lp.prism, axes[k]));
            lp.p_m[k] = v->get<double>();
          }
          r.layout_points.push_back(std::move(lp));
        }
      }
      if (const auto o = p.find("omega_deg"); o != p.end() && !o->is_null()) {
        if (!o->is_number() || !std::isfinite(o->get<double>()))
          return perr(ErrorCode::invalid_params, "'omega_deg' must be a number");
        r.omega_deg = o->get<double>();
      }
      if (const auto w = p.find("window_s"); w != p.end() && !w->is_null()) {
        if (!w->is_number() || !std::isfinite(w->get<double>()) || w->get<double>() <= 0.0)
          return perr(ErrorCode::invalid_params, "'window_s' must be a number of seconds > 0");
        r.window_s = w->get<double>();
      }
      if (const auto g = p.find("group_gap_s"); g != p.end() && !g->is_null()) {
        if (!g->is_number() || !std::isfinite(g->get<double>()) || g->get<double>() <= 0.0)
          return perr(ErrorCode::invalid_params, "'group_gap_s' must be a number of seconds > 0");
        r.group_gap_s = g->get<double>();
      }
      break;
    }
    case Method::calib_rollback:
      PLUMB_TRY_PARAM(sensor_param(p, true, r.sensor));
      PLUMB_TRY_PARAM(opt_string(p, "reason", r.reason));
      if (const auto t = p.find("to"); t != p.end() && !t->is_null()) {
        if (t->is_string() && t->get<std::string>() == "none") {
          r.rollback_to = 0;
        } else if (t->is_number_integer() && t->get<std::int64_t>() >= 1) {
          r.rollback_to = t->get<std::int64_t>();
        } else {
          return perr(ErrorCode::invalid_params,
                      "'to' must be a calibration id (an integer >= 1) or \"none\"");
        }
      }
      break;
  }
#undef PLUMB_TRY_PARAM
  return r;
}

Result<storage::Calibration, ProtocolError> calibration_from_document(
    std::string_view document_json, const std::string& sensor_id, const std::string& model) {
  if (!model.empty() && model != "additive" && model != "mounting") {
    return perr(ErrorCode::invalid_params, "'model' must be \"additive\" or \"mounting\"");
  }
  json doc = json::parse(document_json.begin(), document_json.end(), nullptr, false);
  if (doc.is_discarded() || !doc.is_object()) {
    return perr(ErrorCode::calibration_rejected, "the calibration document is not a JSON object");
  }
  if (doc.contains("additive") && doc.contains("mounting")) {
    return from_solve_report(doc, sensor_id, model);
  }
  if (const auto cals = doc.find("calibrations"); cals != doc.end() && cals->is_array()) {
    // A storage export: the last calibration of this sensor.
    const json* pick = nullptr;
    for (const auto& c : *cals) {
      if (c.is_object() && c.contains("sensor") && c["sensor"] == sensor_id) pick = &c;
    }
    if (pick == nullptr) {
      return perr(ErrorCode::calibration_rejected,
                  fmt::format("the export holds no calibration of sensor {}", sensor_id));
    }
    return from_exported(*pick, sensor_id, model);
  }
  if (doc.contains("model") && doc.contains("parameters")) return from_exported(doc, sensor_id, model);
  return perr(ErrorCode::calibration_rejected,
              "not a calibration document: expected `plumbctl calib solve --json` output or an "
              "exported calibration (model + parameters)");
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

std::string sample_json(const storage::Sample& s) {
  json j;
  j["sensor"] = s.sensor_id;
  j["utc_ns"] = s.time.utc_ns;
  j["utc"] = iso(s.time.utc_ns);
  j["x_deg"] = s.x_deg;
  j["y_deg"] = s.y_deg;
  j["quality"] = s.quality;
  j["temperature_c"] = s.temperature_c ? json(*s.temperature_c) : json(nullptr);
  if (s.corrected) {
    j["xt_deg"] = s.corrected->xt_deg;
    j["yt_deg"] = s.corrected->yt_deg;
    j["tilt_deg"] = s.corrected->tilt_deg;
    j["lean_azimuth_deg"] = s.corrected->lean_azimuth_deg;
    j["calibration_id"] = s.corrected->calibration_id;
  } else {
    j["xt_deg"] = nullptr;
    j["yt_deg"] = nullptr;
    j["tilt_deg"] = nullptr;
    j["lean_azimuth_deg"] = nullptr;
    j["calibration_id"] = nullptr;
  }
  return j.dump(-1, ' ', false, json::error_handler_t::replace);
}

}  // namespace plumb::daemon::protocol
