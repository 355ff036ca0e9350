// SPDX-License-Identifier: Apache-2.0
// Field calibration over the socket, the model side: a session's measurement file to its
// table (calib.session.add), the pairs and the estimate (calib.solve), and calib.apply with
// sessions (model/include/plumb/model/field_session.hpp; docs/protocol.md "Calibration
// sessions").
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "calib_session_internal.hpp"
#include "plumb/daemon/pipeline.hpp"
#include "plumb/daemon/runtime.hpp"
#include "plumb/model/apply.hpp"
#include "plumb/model/calibration.hpp"
#include "plumb/protocol/calibration_document.hpp"
#include "plumb/reading.hpp"
#include "plumb/time.hpp"

namespace plumb::daemon::calib_detail {
namespace {

const config::Sensor* sensor_config(const config::Config& cfg, const std::string& id) {
  for (const auto& s : cfg.sensors) {
    if (s.id == id) return &s;
  }
  return nullptr;
}

// Session readings mapped to sensor X/Y (conventions §4) with the nominal setup: the
// calibration being measured must not be applied to its own readings.
Result<std::vector<model::SessionReading>> mapped_readings(
    const config::Config& cfg, const config::Sensor& sensor,
    const std::vector<storage::SessionReading>& raw) {
  auto plan = model::ApplyPlan::make(sensor_setup(cfg, sensor, ActiveCalibration{}));
  if (!plan) return unexpected(std::move(plan).error());
  std::vector<model::SessionReading> out;
  out.reserve(raw.size());
  for (const auto& r : raw) {
    model::SessionReading m;
    m.utc_ns = r.time.utc_ns;
    m.temperature_c = r.temperature_c;
    m.quality = r.quality;
    // The configured temperature compensation applies before the calibration, as in the
    // pipeline (docs/conventions.md), so the solve sees what the calibration will correct.
    const auto t = plan->apply(r.x_deg, r.y_deg, r.temperature_c);
    if (t.status != model::ApplyStatus::ok) m.quality |= kQualityNonFinite;
    m.x_deg = t.sx_deg;
    m.y_deg = t.sy_deg;
    out.push_back(m);
  }
  return out;
}

}  // namespace

std::string session_add(SlowRequest& q, storage::Reader* rd, Runtime& runtime,
                        const std::atomic<bool>& stopping) {
  const auto& r = q.request;
  if (rd == nullptr) return err(r, ErrorCode::storage_error, "the database cannot be opened");
  auto s = rd->session(r.session_id);
  if (!s) return err(r, ErrorCode::storage_error, s.error().message);
  if (!*s) return err(r, ErrorCode::not_found, fmt::format("no session {}", r.session_id));
  const config::Sensor* sc = q.config ? sensor_config(*q.config, (*s)->sensor_id) : nullptr;
  if (sc == nullptr) {
    return err(r, ErrorCode::not_found,
               fmt::format("session {} is of sensor {}, which is not in the configuration",
                           r.session_id, (*s)->sensor_id));
  }
  auto marks = rd->session_marks(r.session_id);
  if (!marks) return err(r, ErrorCode::storage_error, marks.error().message);
  auto raw = rd->session_readings(r.session_id);
  if (!raw) return err(r, ErrorCode::storage_error, raw.error().message);
  auto readings = mapped_readings(*q.config, *sc, *raw);
  if (!readings) return err(r, ErrorCode::session_rejected, readings.error().message);
  std::vector<std::int64_t> mark_times;
  for (const auto& m : *marks) mark_times.push_back(m.utc_ns);

  model::FieldSessionOptions o;
  o.omega_deg = r.omega_deg;
  // The configured defaults ([calibration], a sensor's calibration_noise_deg;
  // docs/calibration.md "Configuration"), then the request's own window.
  o.window_s = q.config->calibration.settled_window_s;
  o.sensor_noise_deg = sc->calibration_noise_deg.value_or(q.config->calibration.sensor_noise_deg);
  o.max_sigma_deg = q.config->calibration.max_sigma_deg;
  if (r.window_s) o.window_s = *r.window_s;           // docs/calibration.md §4
  if (r.group_gap_s) o.group_gap_s = *r.group_gap_s;  // docs/calibration.md "Grouping", 120 s
  o.sensor_type = sc->type == config::SensorType::atan ? model::SensorType::atan_type
                                                       : model::SensorType::asin_type;
  if (!r.layout_points.empty()) o.layout = r.layout_points;
  const auto format = r.format == "gsi"   ? model::ObservationFormat::gsi
                      : r.format == "csv" ? model::ObservationFormat::csv
                                          : model::ObservationFormat::auto_detect;
  auto table =
      model::compute_field_session(q.file_content, r.file_name, format, mark_times, *readings, o);
  if (!table) {
    return err(r, ErrorCode::session_rejected,
               fmt::format("{}: {} (nothing stored)", r.file_name, table.error().message));
  }
  const std::string table_text = model::to_json(*table);
  json options = {{"format", model::to_string(table->format)},
                  {"omega_deg", r.omega_deg ? json(*r.omega_deg) : json(nullptr)},
                  {"layout_points", r.layout_points.size()},
                  {"window_s", o.window_s},
                  {"group_gap_s", o.group_gap_s},
                  {"sensor_noise_deg", o.sensor_noise_deg},
                  {"max_sigma_deg", o.max_sigma_deg}};
  storage::SessionFile f;
  f.session_id = r.session_id;
  f.name = r.file_name;
  f.format = model::to_string(table->format);
  f.options_json = dump(options);
  f.sha256 = r.sha256;
  f.content = q.file_content;
  f.added_by = q.peer;
  f.added_utc_ns = utc_ns();
  f.result_json = table_text;
  std::future<storage::SqlResult<std::int64_t>> stored;
  if (!runtime.with_writer([&](storage::Writer& w) { stored = w.add_session_file(f); }))
    return err(r, ErrorCode::unavailable, "storage is stopping");
  if (!wait_writer(stored, q, stopping)) return timeout(q);
  auto id = stored.get();
  if (!id) return writer_error(r, id.error());
  f.id = *id;
  spdlog::info("session {}: file {} ({} bytes) added by {}: {} positions, grouping {}",
               r.session_id, f.name, f.content.size(), q.peer, table->positions.size(),
               model::to_string(table->grouping));
  json t = json::parse(table_text, nullptr, false);
  return ok(r, {{"session", r.session_id},
                {"file", file_json(f, f.content.size())},
                {"grouping", model::to_string(table->grouping)},
                {"grouping_note", table->grouping_note},
                {"table", t.is_discarded() ? json(nullptr) : t},
                {"gates", gates_json(model::failed_gates(*table))}});
}

namespace {

// The sessions a solve uses: the given ids, or every session of the sensor with a file; each
// with its latest file's table.
struct UsedSession {
  storage::CalibrationSession session;
  storage::SessionFile file;
  model::FieldSessionTable table;
};

Result<std::vector<UsedSession>, Refusal> used_sessions(const SlowRequest& q, storage::Reader* rd) {
  const auto& r = q.request;
  if (rd == nullptr)
    return unexpected(Refusal{ErrorCode::storage_error, "the database cannot be opened"});
  std::vector<storage::CalibrationSession> chosen;
  if (r.session_ids.empty()) {
    auto all = rd->sessions(r.sensor);
    if (!all) return unexpected(Refusal{ErrorCode::storage_error, all.error().message});
    chosen = std::move(*all);
  } else {
    for (const auto id : r.session_ids) {
      auto s = rd->session(id);
      if (!s) return unexpected(Refusal{ErrorCode::storage_error, s.error().message});
      if (!*s) return unexpected(Refusal{ErrorCode::not_found, fmt::format("no session {}", id)});
      if ((*s)->sensor_id != r.sensor) {
        return unexpected(Refusal{
            ErrorCode::invalid_params,
            fmt::format("session {} is of sensor {}, not {}", id, (*s)->sensor_id, r.sensor)});
      }
      chosen.push_back(**s);
    }
  }
  std::vector<UsedSession> out;
  for (const auto& s : chosen) {
    auto files = rd->session_files(s.id, false);
    if (!files) return unexpected(Refusal{ErrorCode::storage_error, files.error().message});
    if (files->empty()) {
      if (!r.session_ids.empty()) {
        return unexpected(
            Refusal{ErrorCode::session_rejected,
                    fmt::format("session {} has no job file yet (calib session add)", s.id)});
      }
      continue;  // all sessions: those without a file are not part of the solve
    }
    auto table = model::field_session_from_json(files->back().result_json);
    if (!table) {
      return unexpected(Refusal{ErrorCode::internal, fmt::format("session {}: stored table: {}",
                                                                 s.id, table.error().message)});
    }
    out.push_back({s, files->back(), std::move(*table)});
  }
  if (out.empty()) {
    return unexpected(Refusal{ErrorCode::session_rejected,
                              fmt::format("sensor {} has no session with a job file", r.sensor)});
  }
  return out;
}

// Estimator rows of the sessions (ids "1".."N" for one session, "S.N" for several) and the
// pairing details.
struct Pairs {
  std::vector<model::CalibrationSession> rows;
  json sessions = json::array();
  json pairs = json::array();
  std::vector<std::string> gate_failures;  // "session 3 position 2: platform_moved: ..."
};

Pairs make_pairs(const std::vector<UsedSession>& used, const std::vector<std::string>& overrides) {
  Pairs p;
  const bool several = used.size() > 1;
  for (const auto& u : used) {
    json positions = json::array();
    auto rows = model::to_calibration_sessions(u.table);
    std::size_t k = 0;
    for (const auto& pos : u.table.positions) {
      json flags = json::array();
      for (const auto& f : pos.flags) flags.push_back(model::to_string(f.flag));
      const bool usable = pos.usable();
      std::string pair_id;
      if (usable && k < rows.size()) {
        auto row = rows[k++];
        if (several) row.id = fmt::format("{}.{}", u.session.id, row.id);
        pair_id = row.id;
        p.pairs.push_back(
            {{"session", row.id},
             {"measured_pitch_deg", row.measured_pitch_deg},
             {"measured_roll_deg", row.measured_roll_deg},
             {"geodetic_pitch_deg", row.geodetic_pitch_deg},
             {"geodetic_roll_deg", row.geodetic_roll_deg},
             {"measured_pitch_std_deg",
              row.measured_pitch_std_deg ? json(*row.measured_pitch_std_deg) : json(nullptr)},
             {"measured_roll_std_deg",
              row.measured_roll_std_deg ? json(*row.measured_roll_std_deg) : json(nullptr)},
             {"geodetic_pitch_sigma_deg",
              row.geodetic_pitch_sigma_deg ? json(*row.geodetic_pitch_sigma_deg) : json(nullptr)},
             {"geodetic_roll_sigma_deg",
              row.geodetic_roll_sigma_deg ? json(*row.geodetic_roll_sigma_deg) : json(nullptr)},
             {"temperature_c", row.temperature_c ? json(*row.temperature_c) : json(nullptr)}});
        p.rows.push_back(std::move(row));
      }
      positions.push_back({{"position", pos.index + 1},
                           {"pair", usable ? json(pair_id) : json(nullptr)},
                           {"mark_utc_ns", pos.mark_utc_ns},
                           {"file_lines", {pos.first_line, pos.last_line}},
                           {"observations", pos.n_observations},
                           {"n", pos.n_used},
                           {"usable", usable},
                           {"flags", flags}});
    }
    const auto gates = model::failed_gates(u.table, overrides);
    for (const auto& g : gates) {
      p.gate_failures.push_back(fmt::format("session {}: {}", u.session.id, g.message));
    }
    p.sessions.push_back(
        {{"session", u.session.id},
         {"sensor", u.session.sensor_id},
         {"label", u.session.label},
         {"start_utc_ns", u.session.start_utc_ns},
         {"end_utc_ns", u.session.end_utc_ns},
         {"file", {{"file", u.file.id}, {"name", u.file.name}, {"sha256", u.file.sha256}}},
         {"grouping", model::to_string(u.table.grouping)},
         {"grouping_note", u.table.grouping_note},
         {"positions", positions},
         {"gates", gates_json(gates)}});
  }
  return p;
}

}  // namespace

std::string solve(const SlowRequest& q, storage::Reader* rd) {
  const auto& r = q.request;
  auto used = used_sessions(q, rd);
  if (!used) return err(r, used.error().code, used.error().message);
  auto p = make_pairs(*used, {});
  return ok(r, {{"sensor", r.sensor}, {"sessions", p.sessions}, {"pairs", p.pairs}});
}

// calib.apply with sessions: solve here, refuse failed gates not overridden, store and
// activate, then (reprocess_from) queue the background re-correction.
std::string apply_sessions(SlowRequest& q, storage::Reader* rd, Runtime& runtime,
                           const std::atomic<bool>& stopping) {
  const auto& r = q.request;
  auto used = used_sessions(q, rd);
  if (!used) return err(r, used.error().code, used.error().message);
  auto p = make_pairs(*used, r.overrides);
  if (!p.gate_failures.empty()) {
    std::string msg = "quality gates fail (give --override FLAG for each you accept):";
    for (const auto& g : p.gate_failures) msg += "\n  " + g;
    return err(r, ErrorCode::calibration_rejected, msg);
  }
  if (p.rows.size() < 2) {
    return err(r, ErrorCode::calibration_rejected,
               fmt::format("{} usable position(s): a calibration needs at least 2 (3 for the yaw)",
                           p.rows.size()));
  }
  const model::EstimatorOptions eo;
  auto rep = model::estimate_calibration(p.rows, eo);
  if (!rep) return err(r, ErrorCode::calibration_rejected, rep.error().message);
  const auto kind = r.calibration.model.empty()         ? rep->recommended
                    : r.calibration.model == "mounting" ? model::CalibrationModelKind::mounting
                                                        : model::CalibrationModelKind::additive;
  auto cal = model::calibration_from_report(*rep, kind, "");
  if (!cal) return err(r, ErrorCode::calibration_rejected, cal.error().message);
  storage::Calibration c;
  c.sensor_id = r.sensor;
  c.model = model::to_string(kind);
  namespace pp = protocol;  // the stored parameter names (calibration_document.hpp)
  if (kind == model::CalibrationModelKind::additive) {
    c.parameters = {{std::string(pp::kParamPitchCorrectionDeg), cal->pitch_correction_deg,
                     rep->additive.pitch.se_deg},
                    {std::string(pp::kParamRollCorrectionDeg), cal->roll_correction_deg,
                     rep->additive.roll.se_deg}};
  } else {
    const auto& m = rep->mounting;
    c.parameters = {{std::string(pp::kParamYawDeg), cal->yaw_deg, m.yaw_se_deg.value_or(0.0)},
                    {std::string(pp::kParamOffsetXDeg), cal->offset_x_deg, m.offset_pitch_se_deg},
                    {std::string(pp::kParamOffsetYDeg), cal->offset_y_deg, m.offset_roll_se_deg}};
  }
  json sessions = json::array();
  for (const auto& u : *used) {
    sessions.push_back({{"session", u.session.id},
                        {"label", u.session.label},
                        {"file", u.file.id},
                        {"name", u.file.name},
                        {"sha256", u.file.sha256},
                        {"positions", u.table.positions.size()}});
  }
  c.provenance_json = dump({{"source", "plumbd calibration sessions"},
                            {"sessions", sessions},
                            {"overrides", r.overrides},
                            {"positions_used", p.rows.size()},
                            {"recommended", model::to_string(rep->recommended)},
                            {"recommendation", rep->recommendation}});
  c.applied_by = q.peer;
  c.applied_utc_ns = utc_ns();
  q.calibration = c;
  std::string reason = r.reason.empty() ? "plumbctl calib apply --session" : r.reason;
  if (!r.overrides.empty()) {
    reason += "; gates overridden:";
    for (const auto& o : r.overrides) reason += " " + o;
  }
  if (!runtime.with_writer(
          [&](storage::Writer& w) { q.stored = w.add_calibration(c, true, reason); }))
    return err(r, ErrorCode::unavailable, "storage is stopping");
  if (!wait_writer(q.stored, q, stopping)) return timeout(q);
  std::string reply = apply_stored(q, q.stored.get(), runtime);
  return queue_reprocess(q, rd, runtime, stopping, std::move(reply));
}

}  // namespace plumb::daemon::calib_detail
