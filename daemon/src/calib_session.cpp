// SPDX-License-Identifier: Apache-2.0
// Field calibration over the socket, the session side: start, mark, stop, list, show, the
// reprocess jobs and the dispatch (calib_session.hpp; the model side is calib_solve.cpp;
// docs/protocol.md "Calibration sessions", README "Calibrating a sensor").
#include "calib_session.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <future>
#include <nlohmann/json.hpp>

#include "calib_session_internal.hpp"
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
namespace calib_detail {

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

}  // namespace calib_detail

using namespace calib_detail;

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
