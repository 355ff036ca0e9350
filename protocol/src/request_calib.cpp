// SPDX-License-Identifier: Apache-2.0
// The parameters of the calibration methods: calib.apply, calib.rollback, calib.solve,
// calib.reprocess.status and calib.session.* (docs/protocol.md "Calibration sessions").
#include <fmt/format.h>

#include <cmath>
#include <optional>
#include <utility>

#include "params.hpp"
#include "plumb/digest.hpp"
#include "plumb/protocol/calibration_document.hpp"

namespace plumb::protocol::detail {
namespace {

std::optional<ProtocolError> check(const Result<bool, ProtocolError>& res) {
  if (!res) return res.error();
  return std::nullopt;
}

}  // namespace

#define PLUMB_TRY_PARAM(expr) \
  if (auto e_ = check(expr)) return unexpected(std::move(*e_))

Result<bool, ProtocolError> calib_params(const json& p, Request& r) {
  switch (r.method) {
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
        PLUMB_TRY_PARAM(opt_int(p, "reprocess_from_utc_ns", 0, kMaxTimeNs, from));
        r.reprocess_from_utc_ns = from;
      }
      const auto d = p.find("document");
      if (!r.session_ids.empty()) {
        // The daemon solves from its own sessions (provenance names them): no document.
        if (d != p.end() && !d->is_null())
          return perr(ErrorCode::invalid_params, "give 'document' or 'sessions', not both");
        if (!model.empty() && model != kModelAdditive && model != kModelMounting)
          return perr(ErrorCode::invalid_params, "'model' must be \"additive\" or \"mounting\"");
        r.calibration.sensor_id = r.sensor;
        r.calibration.model = model;
        break;
      }
      if (d == p.end() || !d->is_object()) {
        return perr(ErrorCode::invalid_params,
                    "'document' (a JSON object) or 'sessions' is required");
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
      PLUMB_TRY_PARAM(
          opt_int(p, "offset", 0, static_cast<std::int64_t>(kMaxSessionFileBytes), r.offset));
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
        return perr(ErrorCode::invalid_params,
                    "'name' (the file's name, no directory) is required");
      if (auto got =
              opt_int(p, "length", 0, static_cast<std::int64_t>(kMaxSessionFileBytes), r.length);
          !got || !*got) {
        return perr(ErrorCode::invalid_params, "'length' (bytes of the file) is required");
      }
      PLUMB_TRY_PARAM(bounded_string(p, "sha256", 64, r.sha256));
      if (r.sha256.size() != 64)
        return perr(ErrorCode::invalid_params, "'sha256' (64 hex digits) is required");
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
    default:  // the other methods' parameters are read in request.cpp
      break;
  }
#undef PLUMB_TRY_PARAM
  return true;
}

}  // namespace plumb::protocol::detail
