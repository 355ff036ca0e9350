// SPDX-License-Identifier: Apache-2.0
// Field calibration over the socket, worker side (calib_session.hpp; docs/protocol.md
// "Calibration sessions", README "Calibrating a sensor").
#include "calib_session.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <future>
#include <nlohmann/json.hpp>

#include "plumb/daemon/pipeline.hpp"
#include "plumb/daemon/runtime.hpp"
#include "plumb/model/apply.hpp"
#include "plumb/model/calibration.hpp"
#include "plumb/model/field_session.hpp"
#include "plumb/protocol/calibration_document.hpp"
#include "plumb/reading.hpp"
#include "plumb/storage/reader.hpp"
#include "plumb/time.hpp"

namespace plumb::daemon {
namespace {

using json = nlohmann::json;
using protocol::ErrorCode;

std::string dump(const json& j) { return j.dump(-1, ' ', false, json::error_handler_t::replace); }
json iso(std::int64_t utc_ns) { return storage::format_utc_ns(utc_ns); }

std::string err(const protocol::Request& r, ErrorCode code, std::string_view message) {
  return protocol::error_reply(r.id_json, code, message);
}
std::string ok(const protocol::Request& r, const json& result) {
  return protocol::ok_reply(r.id_json, dump(result));
}

// Waits for a writer answer in 50 ms slices (a stopping daemon does not wait it out).
template <class T>
bool wait_writer(std::future<T>& f, const SlowRequest& q, const std::atomic<bool>& stopping) {
  if (!f.valid()) return false;
  const auto deadline = std::chrono::steady_clock::now() + q.storage_wait;
  while (f.wait_for(std::chrono::milliseconds(50)) != std::future_status::ready) {
    if (stopping.load() || std::chrono::steady_clock::now() >= deadline) return false;
  }
  return true;
}

std::string timeout(const SlowRequest& q) {
  return err(q.request, ErrorCode::storage_timeout,
             fmt::format("storage did not answer within {:g} s (disk stalled?); the change is "
                         "made when it does (check calib session show)",
                         std::chrono::duration<double>(q.storage_wait).count()));
}

// Writer refusals of session steps (SQLITE_NOTFOUND / SQLITE_CONSTRAINT with a message for
// people) are session_rejected; anything else is a storage error.
std::string writer_error(const protocol::Request& r, const storage::SqlError& e) {
  const int primary = e.code & 0xff;
  if (primary == SQLITE_NOTFOUND || primary == SQLITE_CONSTRAINT)
    return err(r, ErrorCode::session_rejected, e.message);
  return err(r, ErrorCode::storage_error, e.message);
}

json session_json(const storage::CalibrationSession& s) {
  return {{"session", s.id},
          {"sensor", s.sensor_id},
          {"label", s.label},
          {"state", s.end_utc_ns == 0 ? "open" : "stopped"},
          {"start_utc_ns", s.start_utc_ns},
          {"start_utc", iso(s.start_utc_ns)},
          {"end_utc_ns", s.end_utc_ns == 0 ? json(nullptr) : json(s.end_utc_ns)},
          {"end_utc", s.end_utc_ns == 0 ? json(nullptr) : iso(s.end_utc_ns)}};
}

json marks_json(const std::vector<storage::SessionMark>& marks) {
  json a = json::array();
  for (const auto& m : marks)
    a.push_back({{"mark", m.seq}, {"utc_ns", m.utc_ns}, {"utc", iso(m.utc_ns)}, {"note", m.note}});
  return a;
}

json file_json(const storage::SessionFile& f, std::size_t length) {
  json options = json::parse(f.options_json, nullptr, false);
  return {{"file", f.id},
          {"name", f.name},
          {"format", f.format},
          {"length", length},
          {"sha256", f.sha256},
          {"options", options.is_discarded() ? json::object() : options},
          {"added_by", f.added_by},
          {"added_utc_ns", f.added_utc_ns},
          {"added_utc", iso(f.added_utc_ns)}};
}

std::string session_start(SlowRequest& q, const std::atomic<bool>& stopping) {
  const auto& r = q.request;
  if (!wait_writer(q.stored, q, stopping)) return timeout(q);
  auto id = q.stored.get();
  if (!id) return writer_error(r, id.error());
  spdlog::info("calibration session {} of sensor {} started by {}", *id, r.sensor, q.peer);
  storage::CalibrationSession s{*id, r.sensor, q.at_utc_ns, 0, r.label};
  return ok(r, session_json(s));
}

std::string session_mark(SlowRequest& q, const std::atomic<bool>& stopping) {
  const auto& r = q.request;
  if (!wait_writer(q.stored, q, stopping)) return timeout(q);
  auto seq = q.stored.get();
  if (!seq) return writer_error(r, seq.error());
  return ok(r, {{"session", r.session_id},
                {"mark", *seq},
                {"utc_ns", q.at_utc_ns},
                {"utc", iso(q.at_utc_ns)},
                {"note", r.label}});
}

std::string session_stop(SlowRequest& q, storage::Reader* rd, const std::atomic<bool>& stopping) {
  const auto& r = q.request;
  if (!wait_writer(q.stored_status, q, stopping)) return timeout(q);
  if (auto st = q.stored_status.get(); !st) return writer_error(r, st.error());
  json j = {{"session", r.session_id}, {"end_utc_ns", q.at_utc_ns}, {"end_utc", iso(q.at_utc_ns)}};
  if (rd != nullptr) {
    if (auto s = rd->session(r.session_id); s && *s) j = session_json(**s);
    if (auto m = rd->session_marks(r.session_id)) j["marks"] = m->size();
    if (auto n = rd->db().query_int(
            fmt::format("SELECT count(*) FROM session_readings WHERE session={}", r.session_id)
                .c_str()))
      j["readings"] = *n;
  }
  spdlog::info("calibration session {} stopped by {}", r.session_id, q.peer);
  return ok(r, j);
}

std::string session_list(const SlowRequest& q, storage::Reader* rd) {
  const auto& r = q.request;
  if (rd == nullptr) return err(r, ErrorCode::storage_error, "the database cannot be opened");
  auto all = rd->all_sessions();
  if (!all) return err(r, ErrorCode::storage_error, all.error().message);
  json a = json::array();
  for (const auto& s : *all) {
    if (!r.sensor.empty() && s.sensor_id != r.sensor) continue;
    json j = session_json(s);
    auto marks = rd->session_marks(s.id);
    auto files = rd->session_files(s.id, false);
    if (!marks || !files) return err(r, ErrorCode::storage_error, "session marks or files");
    j["marks"] = marks->size();
    j["files"] = files->size();
    a.push_back(std::move(j));
  }
  return ok(r, {{"sessions", a}});
}

json gates_json(const std::vector<model::GateFailure>& gates) {
  json a = json::array();
  for (const auto& g : gates) {
    a.push_back({{"position", g.position ? json(*g.position + 1) : json(nullptr)},
                 {"flag", g.flag},
                 {"message", g.message}});
  }
  return a;
}

// The session, its marks and files, and the table of its latest file.
std::string session_show(const SlowRequest& q, storage::Reader* rd) {
  const auto& r = q.request;
  if (rd == nullptr) return err(r, ErrorCode::storage_error, "the database cannot be opened");
  auto s = rd->session(r.session_id);
  if (!s) return err(r, ErrorCode::storage_error, s.error().message);
  if (!*s) return err(r, ErrorCode::not_found, fmt::format("no session {}", r.session_id));
  auto marks = rd->session_marks(r.session_id);
  if (!marks) return err(r, ErrorCode::storage_error, marks.error().message);
  auto files = rd->session_files(r.session_id, false);
  if (!files) return err(r, ErrorCode::storage_error, files.error().message);
  auto lengths = rd->db().prepare("SELECT length(content) FROM session_files WHERE id=?1", false);
  json j = session_json(**s);
  j["marks"] = marks_json(*marks);
  json fa = json::array();
  for (const auto& f : *files) {
    std::size_t length = 0;
    if (lengths) {
      lengths->reset();
      lengths->bind(1, f.id);
      if (lengths->step() == SQLITE_ROW) length = static_cast<std::size_t>(lengths->col_int(0));
    }
    fa.push_back(file_json(f, length));
  }
  j["files"] = fa;
  // The latest file's table, its failed quality gates (those calib apply refuses unless
  // overridden) and the CSV the offline `calib solve FILE` reads (model::to_solve_csv), so
  // that the two solve paths can be compared (docs/protocol.md calib.session.show).
  j["table"] = nullptr;
  j["gates"] = nullptr;
  j["solve_csv"] = nullptr;
  if (!files->empty()) {
    json t = json::parse(files->back().result_json, nullptr, false);
    if (!t.is_discarded()) j["table"] = t;
    auto table = model::field_session_from_json(files->back().result_json);
    if (!table) {
      return err(r, ErrorCode::internal,
                 fmt::format("session {}: stored table: {}", r.session_id, table.error().message));
    }
    j["gates"] = gates_json(model::failed_gates(*table));
    j["solve_csv"] = model::to_solve_csv(*table);
  }
  if (auto n = rd->db().query_int(
          fmt::format("SELECT count(*) FROM session_readings WHERE session={}", r.session_id)
              .c_str()))
    j["readings"] = *n;
  return ok(r, j);
}

struct Refusal {
  ErrorCode code = ErrorCode::internal;
  std::string message;
};

json job_json(const storage::ReprocessJob& j) {
  const double fraction = j.total_rows > 0
                              ? static_cast<double>(j.done_rows) / static_cast<double>(j.total_rows)
                              : (j.state == "done" ? 1.0 : 0.0);
  return {{"job", j.id},
          {"sensor", j.sensor_id},
          {"calibration_id", j.calibration_id},
          {"state", j.state},
          {"from_utc_ns", j.from_utc_ns},
          {"from_utc", iso(j.from_utc_ns)},
          {"to_utc_ns", j.to_utc_ns},
          {"to_utc", iso(j.to_utc_ns)},
          {"next_utc_ns", j.next_utc_ns},
          {"done", j.done_rows},
          {"total", j.total_rows},
          {"fraction", fraction},
          {"started_utc_ns", j.started_utc_ns},
          {"updated_utc_ns", j.updated_utc_ns},
          {"error", j.error}};
}

std::string reprocess_status(const SlowRequest& q, storage::Reader* rd) {
  const auto& r = q.request;
  if (rd == nullptr) return err(r, ErrorCode::storage_error, "the database cannot be opened");
  auto jobs = rd->reprocess_jobs(r.sensor);
  if (!jobs) return err(r, ErrorCode::storage_error, jobs.error().message);
  json a = json::array();
  for (const auto& j : *jobs) a.push_back(job_json(j));
  return ok(r, {{"jobs", a}});
}

// ---- the model side: tables, pairs, solve, apply (model/include/plumb/model/field_session.hpp)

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

}  // namespace

std::string queue_reprocess(SlowRequest& q, storage::Reader* rd, Runtime& runtime,
                            const std::atomic<bool>& stopping, std::string reply) {
  const auto& r = q.request;
  const storage::Calibration& c = q.calibration;
  if (!r.reprocess_from_utc_ns) return reply;
  json j = json::parse(reply, nullptr, false);
  if (j.is_discarded() || !j.value("ok", false)) return reply;
  // The job: from the given time (0 = the first stored sample) to the moment the new
  // calibration took effect; samples after it are already corrected with it.
  storage::ReprocessJob job;
  job.sensor_id = r.sensor;
  job.calibration_id = j["result"].value("calibration_id", std::int64_t{0});
  job.from_utc_ns = *r.reprocess_from_utc_ns;
  job.to_utc_ns = c.applied_utc_ns;
  job.next_utc_ns = job.from_utc_ns;
  job.state = "running";
  job.started_utc_ns = utc_ns();
  job.updated_utc_ns = job.started_utc_ns;
  if (rd != nullptr) {
    auto st = rd->db().prepare(
        "SELECT count(*) FROM samples s JOIN sensors n ON n.id = s.sensor WHERE n.name=?1 AND "
        "s.utc_ns >= ?2 AND s.utc_ns < ?3",
        false);
    if (st) {
      st->bind(1, std::string_view(job.sensor_id));
      st->bind(2, job.from_utc_ns);
      st->bind(3, job.to_utc_ns);
      if (st->step() == SQLITE_ROW) job.total_rows = st->col_int(0);
    }
  }
  std::future<storage::SqlResult<std::int64_t>> saved;
  if (!runtime.with_writer([&](storage::Writer& w) { saved = w.save_reprocess_job(job); }))
    return err(r, ErrorCode::unavailable, "storage is stopping");
  if (!wait_writer(saved, q, stopping)) return timeout(q);
  auto id = saved.get();
  if (!id) return err(r, ErrorCode::storage_error, id.error().message);
  job.id = *id;
  spdlog::info("sensor {}: reprocess job {} queued ({} samples from {})", job.sensor_id, job.id,
               job.total_rows, storage::format_utc_ns(job.from_utc_ns));
  j["result"]["reprocess"] = job_json(job);
  return protocol::ok_reply(q.request.id_json, dump(j["result"]));
}

std::optional<std::string> answer_calib_session(SlowRequest& q, storage::Reader* reader,
                                                Runtime& runtime,
                                                const std::atomic<bool>& stopping) {
  using protocol::Method;
  switch (q.request.method) {
    case Method::calib_session_start:
      return session_start(q, stopping);
    case Method::calib_session_mark:
      return session_mark(q, stopping);
    case Method::calib_session_stop:
      return session_stop(q, reader, stopping);
    case Method::calib_session_list:
      return session_list(q, reader);
    case Method::calib_session_show:
      return session_show(q, reader);
    case Method::calib_reprocess_status:
      return reprocess_status(q, reader);
    case Method::calib_session_add:
      return session_add(q, reader, runtime, stopping);
    case Method::calib_solve:
      return solve(q, reader);
    case Method::calib_apply:
      if (q.request.session_ids.empty()) return std::nullopt;
      return apply_sessions(q, reader, runtime, stopping);
    default:
      return std::nullopt;
  }
}

}  // namespace plumb::daemon
