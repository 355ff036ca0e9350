// SPDX-License-Identifier: Apache-2.0
// calib.apply's calibration document -> the calibration to store (calibration_document.hpp).
#include "plumb/protocol/calibration_document.hpp"

#include <fmt/format.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <tuple>
#include <utility>

#include "params.hpp"

namespace plumb::protocol {
namespace {

namespace sr = solve_report;
using detail::perr;
using json = nlohmann::json;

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
    const auto it = doc.find(sr::kRecommended);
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
  if (model == kModelAdditive) {
    const auto add = doc.find(sr::kAdditive);
    if (add == doc.end() || !add->is_object()) {
      return perr(ErrorCode::calibration_rejected, "calib solve document without 'additive'");
    }
    for (const auto& [axis, name] : {std::pair{sr::kPitch, kParamPitchCorrectionDeg},
                                     std::pair{sr::kRoll, kParamRollCorrectionDeg}}) {
      const auto a = add->find(axis);
      if (a == add->end() || !a->is_object() || !a->contains(sr::kMeanDeg)) {
        return perr(ErrorCode::calibration_rejected,
                    fmt::format("calib solve document: additive.{}.mean_deg missing", axis));
      }
      auto v = finite_number((*a)[sr::kMeanDeg], fmt::format("additive.{}.mean_deg", axis));
      if (!v) return unexpected(std::move(v).error());
      double se = 0.0;
      if (const auto s = a->find(sr::kSeDeg); s != a->end() && s->is_number())
        se = s->get<double>();
      c.parameters.push_back({std::string(name), *v, std::isfinite(se) ? se : 0.0});
    }
  } else if (model == kModelMounting) {
    const auto m = doc.find(sr::kMounting);
    if (m == doc.end() || !m->is_object()) {
      return perr(ErrorCode::calibration_rejected, "calib solve document without 'mounting'");
    }
    const auto est = m->find(sr::kYawEstimable);
    if (est == m->end() || !est->is_boolean() || !est->get<bool>()) {
      return perr(ErrorCode::calibration_rejected,
                  "the mounting model needs an estimable yaw (the document says it is not); "
                  "apply the additive model instead");
    }
    for (const auto& [key, se_key, name] :
         {std::tuple{sr::kYawDeg, sr::kYawSeDeg, kParamYawDeg},
          std::tuple{sr::kOffsetXDeg, sr::kOffsetPitchSeDeg, kParamOffsetXDeg},
          std::tuple{sr::kOffsetYDeg, sr::kOffsetRollSeDeg, kParamOffsetYDeg}}) {
      const auto v = m->find(key);
      if (v == m->end()) {
        return perr(ErrorCode::calibration_rejected,
                    fmt::format("calib solve document: mounting.{} missing", key));
      }
      auto x = finite_number(*v, fmt::format("mounting.{}", key));
      if (!x) return unexpected(std::move(x).error());
      double se = 0.0;
      if (const auto s = m->find(se_key); s != m->end() && s->is_number()) se = s->get<double>();
      c.parameters.push_back({std::string(name), *x, std::isfinite(se) ? se : 0.0});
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
  if (const auto s = doc.find("sensor"); s != doc.end() && s->is_string())
    prov["exported_sensor"] = *s;
  c.provenance_json = prov.dump();
  return c;
}

}  // namespace

Result<storage::Calibration, ProtocolError> calibration_from_document(
    std::string_view document_json, const std::string& sensor_id, const std::string& model) {
  if (!model.empty() && model != kModelAdditive && model != kModelMounting) {
    return perr(ErrorCode::invalid_params, "'model' must be \"additive\" or \"mounting\"");
  }
  json doc = json::parse(document_json.begin(), document_json.end(), nullptr, false);
  if (doc.is_discarded() || !doc.is_object()) {
    return perr(ErrorCode::calibration_rejected, "the calibration document is not a JSON object");
  }
  if (doc.contains(sr::kAdditive) && doc.contains(sr::kMounting)) {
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
  if (doc.contains("model") && doc.contains("parameters"))
    return from_exported(doc, sensor_id, model);
  return perr(ErrorCode::calibration_rejected,
              "not a calibration document: expected `plumbctl calib solve --json` output or an "
              "exported calibration (model + parameters)");
}

}  // namespace plumb::protocol
