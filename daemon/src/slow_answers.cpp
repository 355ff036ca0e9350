// SPDX-License-Identifier: Apache-2.0
// The worker side of the socket protocol's answers: history, events, latest, calibration
// history and show, and the storage steps of calib.apply and rollback, from the SlowRequest
// and the worker's own read connection only (request_handler.hpp).
#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <sqlite3.h>

#include <algorithm>
#include <chrono>

#include "alarm_requests.hpp"
#include "calib_session.hpp"
#include "export_page.hpp"
#include "plumb/daemon/pipeline.hpp"
#include "plumb/daemon/runtime.hpp"
#include "plumb/time.hpp"
#include "reply_json.hpp"
#include "request_handler.hpp"
#include "sample_json.hpp"
#include "tower_reference.hpp"
#include "writer_wait.hpp"

namespace plumb::daemon {

using namespace reply;

namespace {

json parameters_json(const std::vector<storage::CalibrationParameter>& ps) {
  json a = json::array();
  for (const auto& p : ps)
    a.push_back({{"name", p.name}, {"value", p.value}, {"std_error", p.std_error}});
  return a;
}

json calibration_json(const storage::Calibration& c) {
  json j;
  j["id"] = c.id;
  j["sensor"] = c.sensor_id;
  j["model"] = c.model;
  j["parameters"] = parameters_json(c.parameters);
  j["provenance"] = json::parse(c.provenance_json, nullptr, false);
  if (j["provenance"].is_discarded()) j["provenance"] = c.provenance_json;
  j["applied_by"] = c.applied_by;
  j["applied_utc_ns"] = c.applied_utc_ns;
  j["applied_utc"] = iso(c.applied_utc_ns);
  return j;
}

std::string history(const protocol::Request& r, storage::Reader* rd) {
  if (rd == nullptr) return err(r, ErrorCode::storage_error, "the database cannot be opened");
  auto h = rd->history(r.sensor, r.from_utc_ns, r.to_utc_ns, r.points);
  if (!h) return err(r, ErrorCode::storage_error, h.error().message);
  const bool raw = r.values == protocol::HistoryValues::raw;
  json pts = json::array();
  for (std::size_t i = 0; i < h->points.size(); ++i) {
    const auto& p = h->points[i];
    const auto count = raw ? p.count : p.corrected_count;
    if (count == 0) continue;
    const auto& a = raw ? p.x : p.xt;
    const auto& b = raw ? p.y : p.yt;
    const char* an = raw ? "x" : "xt";
    const char* bn = raw ? "y" : "yt";
    json q;
    q["utc_ns"] = p.start_utc_ns;
    q["utc"] = iso(p.start_utc_ns);
    q["count"] = count;
    q[fmt::format("{}_deg", an)] = a.mean_deg;
    q[fmt::format("{}_min_deg", an)] = a.min_deg;
    q[fmt::format("{}_max_deg", an)] = a.max_deg;
    q[fmt::format("{}_std_deg", an)] = a.std_deg;
    q[fmt::format("{}_deg", bn)] = b.mean_deg;
    q[fmt::format("{}_min_deg", bn)] = b.min_deg;
    q[fmt::format("{}_max_deg", bn)] = b.max_deg;
    q[fmt::format("{}_std_deg", bn)] = b.std_deg;
    // The calibration of the point's corrected values; null with "calibration_ids" when the
    // point mixes two or more (docs/protocol.md "history").
    const auto& ids = h->calibration_ids[i];
    q["calibration_id"] = ids.size() == 1 ? json(ids[0]) : json(nullptr);
    if (ids.size() > 1) q["calibration_ids"] = ids;
    pts.push_back(std::move(q));
  }
  return ok(r, {{"sensor", r.sensor},
                {"values", raw ? "raw" : "corrected"},
                {"source", storage::to_string(h->source)},
                {"step_ns", h->step_ns},
                {"first_utc_ns", h->first_utc_ns},
                {"from_utc_ns", r.from_utc_ns},
                {"to_utc_ns", r.to_utc_ns},
                {"points", pts}});
}

bool event_selected(const protocol::Request& r, const storage::Event& e) {
  if (e.time.utc_ns < r.from_utc_ns || e.time.utc_ns >= r.to_utc_ns) return false;
  if (!r.sensor.empty() && e.sensor_id != r.sensor) return false;
  const std::string kind = storage::to_string(e.kind);
  return r.kinds.empty() || std::find(r.kinds.begin(), r.kinds.end(), kind) != r.kinds.end();
}

// Stored events from the database, and the writer's not yet stored ones (a storage fault
// keeps them in memory until writing resumes: issue 17) marked "stored": false, with id null.
// The database may be unreadable then: the unstored events are still served, with
// "storage_error" saying why the stored ones are missing.
std::string events(const SlowRequest& q, storage::Reader* rd) {
  const auto& r = q.request;
  struct Row {
    const storage::Event* event;
    std::int64_t id;  // 0: not stored
  };
  std::vector<Row> keep;
  std::string storage_error;
  storage::SqlResult<std::vector<storage::StoredEvent>> ev = std::vector<storage::StoredEvent>{};
  if (rd == nullptr) {
    storage_error = "the database cannot be opened";
  } else {
    ev = rd->events(r.from_utc_ns, r.to_utc_ns, protocol::kMaxEvents);
    if (!ev) storage_error = ev.error().message;
  }
  if (!storage_error.empty() && q.unstored_events.empty())
    return err(r, ErrorCode::storage_error, storage_error);
  if (ev) {
    for (const auto& e : *ev) {
      if (event_selected(r, e.event)) keep.push_back({&e.event, e.id});
    }
  }
  for (const auto& u : q.unstored_events) {
    if (!event_selected(r, u)) continue;
    // Stored between the writer's snapshot and this read: shown once, as stored.
    const bool stored_meanwhile = ev && std::any_of(ev->begin(), ev->end(), [&](const auto& s) {
                                    return s.event.time.utc_ns == u.time.utc_ns &&
                                           s.event.kind == u.kind && s.event.detail == u.detail &&
                                           s.event.sensor_id == u.sensor_id;
                                  });
    if (!stored_meanwhile) keep.push_back({&u, 0});
  }
  std::stable_sort(keep.begin(), keep.end(), [](const Row& a, const Row& b) {
    return a.event->time.utc_ns < b.event->time.utc_ns;
  });
  // The most recent `limit`, oldest first.
  const std::size_t limit = static_cast<std::size_t>(r.limit);
  const std::size_t first = keep.size() > limit ? keep.size() - limit : 0;
  json a = json::array();
  for (std::size_t i = first; i < keep.size(); ++i) {
    const auto& e = *keep[i].event;
    a.push_back({{"id", keep[i].id == 0 ? json(nullptr) : json(keep[i].id)},
                 {"utc_ns", e.time.utc_ns},
                 {"utc", iso(e.time.utc_ns)},
                 {"kind", storage::to_string(e.kind)},
                 {"sensor", e.sensor_id.empty() ? json(nullptr) : json(e.sensor_id)},
                 {"detail", e.detail},
                 {"stored", keep[i].id != 0}});
  }
  json result = {{"events", a}, {"truncated", first > 0}};
  if (!storage_error.empty()) result["storage_error"] = storage_error;
  return ok(r, result);
}

std::string calib_show(const SlowRequest& q, storage::Reader* rd) {
  const auto& r = q.request;
  if (rd == nullptr) return err(r, ErrorCode::storage_error, "the database cannot be opened");
  json a = json::array();
  for (const auto& id_of : q.sensor_ids) {
    if (!r.sensor.empty() && id_of != r.sensor) continue;
    auto id = rd->active_calibration(id_of);
    if (!id) return err(r, ErrorCode::storage_error, id.error().message);
    json j = {{"sensor", id_of}, {"calibration_id", *id}};
    if (auto v = q.pipeline_calibration_ids.find(id_of); v != q.pipeline_calibration_ids.end()) {
      j["pipeline_calibration_id"] = v->second;
    }
    if (*id != 0) {
      auto all = rd->calibrations(id_of);
      if (!all) return err(r, ErrorCode::storage_error, all.error().message);
      for (const auto& c : *all) {
        if (c.id == *id) j["calibration"] = calibration_json(c);
      }
    } else {
      j["calibration"] = nullptr;
    }
    a.push_back(std::move(j));
  }
  return ok(r, {{"sensors", a}});
}

std::string calib_history(const SlowRequest& q, storage::Reader* rd) {
  const auto& r = q.request;
  if (rd == nullptr) return err(r, ErrorCode::storage_error, "the database cannot be opened");
  json a = json::array();
  for (const auto& id_of : q.sensor_ids) {
    if (!r.sensor.empty() && id_of != r.sensor) continue;
    auto cals = rd->calibrations(id_of);
    auto acts = rd->activations(id_of);
    if (!cals) return err(r, ErrorCode::storage_error, cals.error().message);
    if (!acts) return err(r, ErrorCode::storage_error, acts.error().message);
    json cj = json::array();
    for (const auto& c : *cals) cj.push_back(calibration_json(c));
    json aj = json::array();
    for (const auto& x : *acts) {
      aj.push_back({{"id", x.id},
                    {"calibration_id", x.calibration_id},
                    {"activated_by", x.activated_by},
                    {"utc_ns", x.utc_ns},
                    {"utc", iso(x.utc_ns)},
                    {"reason", x.reason}});
    }
    a.push_back({{"sensor", id_of}, {"calibrations", cj}, {"activations", aj}});
  }
  return ok(r, {{"sensors", a}});
}

// calib.apply once the writer has answered: the pipeline corrects new readings with it.
std::string apply_stored_impl(SlowRequest& q, storage::SqlResult<std::int64_t> id,
                              Runtime& runtime) {
  const auto& r = q.request;
  if (!id) return err(r, ErrorCode::storage_error, id.error().message);
  storage::Calibration c = q.calibration;
  c.id = *id;
  auto active = from_stored(c);
  if (!active) return err(r, ErrorCode::calibration_rejected, active.error().message);
  if (auto s = runtime.set_calibration(r.sensor, *active); !s) {
    return err(r, ErrorCode::calibration_rejected,
               fmt::format("stored as calibration {} but the pipeline rejected it: {}", c.id,
                           s.error().message));
  }
  spdlog::info("calibration {} ({}) applied to sensor {} by {}", c.id, c.model, r.sensor,
               c.applied_by);
  return ok(r, {{"sensor", r.sensor},
                {"calibration_id", c.id},
                {"calibration", calibration_json(c)},
                {"effective_utc_ns", c.applied_utc_ns},
                {"effective_utc", iso(c.applied_utc_ns)}});
}

// calib.rollback once the writer has answered with the calibration active now (0: none).
std::string rollback_stored(SlowRequest& q, storage::SqlResult<std::int64_t> id,
                            storage::Reader* rd, Runtime& runtime) {
  const auto& r = q.request;
  if (!id) return err(r, ErrorCode::not_found, id.error().message);
  ActiveCalibration active;  // id 0: none
  if (*id != 0) {
    if (rd == nullptr) return err(r, ErrorCode::storage_error, "the database cannot be opened");
    auto all = rd->calibrations(r.sensor);
    if (!all) return err(r, ErrorCode::storage_error, all.error().message);
    const auto it = std::find_if(all->begin(), all->end(),
                                 [&](const storage::Calibration& c) { return c.id == *id; });
    if (it == all->end())
      return err(r, ErrorCode::not_found, fmt::format("calibration {} not found", *id));
    auto a = from_stored(*it);
    if (!a) return err(r, ErrorCode::calibration_rejected, a.error().message);
    active = *a;
  }
  if (auto s = runtime.set_calibration(r.sensor, active); !s) {
    return err(r, ErrorCode::calibration_rejected, s.error().message);
  }
  spdlog::info("sensor {}: rolled back to calibration {} by {}", r.sensor, *id, q.peer);
  return ok(r, {{"sensor", r.sensor}, {"calibration_id", *id}});
}

std::string latest(const SlowRequest& q, storage::Reader* rd) {
  json a = json::array();
  for (const auto& [id, sample] : q.latest) {
    if (sample) {
      a.push_back(sample_to_json(*sample));
    } else if (rd != nullptr) {  // nothing polled since start: the last stored one
      if (auto s = rd->latest(id); s && *s) a.push_back(sample_to_json((*s)->sample));
    }
  }
  return ok(q.request, {{"samples", a}});
}

}  // namespace

std::string apply_stored(SlowRequest& q, storage::SqlResult<std::int64_t> id, Runtime& runtime) {
  return apply_stored_impl(q, std::move(id), runtime);
}

std::string finish_change(SlowRequest& q, storage::Reader* reader, Runtime& runtime) {
  auto id = q.stored.get();
  if (q.request.method == protocol::Method::calib_apply)
    return apply_stored_impl(q, std::move(id), runtime);
  return rollback_stored(q, std::move(id), reader, runtime);
}

SlowAnswer answer_slow(SlowRequest& q, storage::Reader* reader, Runtime& runtime,
                       const std::atomic<bool>& stopping,
                       const std::function<void()>& before_finish) {
  using protocol::Method;
  const auto& r = q.request;
  if (auto a = answer_calib_session(q, reader, runtime, stopping)) return {std::move(*a)};
  if (auto a = answer_alarm_ack(q, stopping)) return {std::move(*a)};
  if (auto a = answer_tower_change(q, reader, stopping)) {
    if (r.method == Method::tower_set_reference) alarm_reference_changed(q, reader, runtime);
    return {std::move(*a)};
  }
  switch (r.method) {
    case Method::history:
      return {history(r, reader)};
    case Method::export_samples:
      return {export_page(r, reader)};
    case Method::events:
      return {events(q, reader)};
    case Method::calib_show:
      return {calib_show(q, reader)};
    case Method::calib_history:
      return {calib_history(q, reader)};
    case Method::latest:
      return {latest(q, reader)};
    case Method::calib_apply:
    case Method::calib_rollback: {
      if (!q.stored.valid()) return {err(r, ErrorCode::internal, "no storage command")};
      if (!wait_writer(q.stored, q, stopping)) {
        const double s = std::chrono::duration<double>(q.storage_wait).count();
        return {err(r, ErrorCode::storage_timeout,
                    r.method == Method::calib_apply
                        ? fmt::format("storage did not take the calibration within {:g} s (disk "
                                      "stalled?); it is applied when storage answers (check "
                                      "calib show)",
                                      s)
                        : fmt::format("storage did not answer the rollback within {:g} s (disk "
                                      "stalled?); it takes effect when storage answers (check "
                                      "calib show)",
                                      s)),
                true};
      }
      if (before_finish) before_finish();
      if (r.method == Method::calib_apply) {
        // A document's calibration may be reprocessed as a session's is (calib_session.hpp).
        return {queue_reprocess(q, reader, runtime, stopping, finish_change(q, reader, runtime))};
      }
      return {finish_change(q, reader, runtime)};
    }
    default:
      break;
  }
  return {err(r, ErrorCode::internal, "not a slow request")};
}

}  // namespace plumb::daemon
