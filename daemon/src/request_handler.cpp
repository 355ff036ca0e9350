// SPDX-License-Identifier: Apache-2.0
// The answers of the socket protocol's methods: from the Runtime on the loop, from storage on a
// worker (request_handler.hpp).
#include "request_handler.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <sqlite3.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>

#include "alarm_requests.hpp"
#include "calib_session.hpp"
#include "export_page.hpp"
#include "plumb/daemon/pipeline.hpp"
#include "plumb/daemon/runtime.hpp"
#include "plumb/digest.hpp"
#include "plumb/time.hpp"
#include "plumb/version.hpp"
#include "sample_json.hpp"
#include "tower_reference.hpp"

namespace plumb::daemon {
namespace {

// VmRSS of this process in kB (proc(5)), -1 when unreadable.
long resident_kb() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::strtol(line.c_str() + 6, nullptr, 10);
  }
  return -1;
}

using json = nlohmann::json;
using protocol::ErrorCode;

std::string dump(const json& j) { return j.dump(-1, ' ', false, json::error_handler_t::replace); }

json iso(std::int64_t utc_ns) { return storage::format_utc_ns(utc_ns); }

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

std::string err(const protocol::Request& r, ErrorCode code, std::string_view message) {
  return protocol::error_reply(r.id_json, code, message);
}

std::string ok(const protocol::Request& r, const json& result) {
  return protocol::ok_reply(r.id_json, dump(result));
}

}  // namespace

bool RequestHandler::known_sensor(const std::string& id) const {
  const auto& s = runtime_.config().sensors;
  return std::any_of(s.begin(), s.end(), [&](const config::Sensor& c) { return c.id == id; });
}

std::optional<Lane> RequestHandler::lane_of(const protocol::Request& r) const {
  using protocol::Method;
  if (r.method == Method::tower && is_tower_change_request(r)) return Lane::read;  // since
  switch (r.method) {
    case Method::tower_set_reference:
      return Lane::change;
    case Method::tower_history:
    case Method::history:
    case Method::export_samples:
    case Method::events:
    case Method::calib_show:
    case Method::calib_history:
    case Method::calib_session_show:
    case Method::calib_session_list:
    case Method::calib_solve:
    case Method::calib_reprocess_status:
      return Lane::read;
    case Method::calib_apply:
    case Method::calib_rollback:
    case Method::calib_session_start:
    case Method::calib_session_mark:
    case Method::calib_session_stop:
    case Method::calib_session_add:
    case Method::alarms_ack:  // acknowledged on the loop, answered once committed
      return Lane::change;
    case Method::calib_session_upload:
      return std::nullopt;  // into memory on the loop (bounded), no storage
    case Method::latest:
      // From memory, unless a sensor has not been polled since start (its last stored one).
      for (const auto& v : runtime_.sensors()) {
        if ((r.sensor.empty() || v.id == r.sensor) && !v.latest) return Lane::read;
      }
      return std::nullopt;
    case Method::status:
    case Method::sensors:
    case Method::tower:
    case Method::reload:
    case Method::watch:
    case Method::alarms:  // from memory (alarm_requests.hpp)
      return std::nullopt;
  }
  return std::nullopt;
}

std::variant<std::string, SlowRequest> RequestHandler::handle(const protocol::Request& r,
                                                              const PeerCredentials& peer,
                                                              std::size_t clients) {
  using protocol::Method;
  if (!r.sensor.empty() && !known_sensor(r.sensor)) {
    return err(r, ErrorCode::not_found,
               fmt::format("no sensor '{}' in the configuration", r.sensor));
  }
  if (const auto lane = lane_of(r)) {
    if (is_tower_change_request(r)) {
      SlowRequest q = slow(r, peer, *lane);
      if (auto e = prepare_tower_change(q, runtime_)) return std::move(*e);
      return q;
    }
    if (r.method == Method::alarms_ack) {
      SlowRequest q = slow(r, peer, *lane);
      if (auto e = prepare_alarm_ack(q, runtime_)) return std::move(*e);
      return q;
    }
    if (r.method == Method::calib_session_add) {
      const auto it = uploads_.find(r.upload_id);
      if (it == uploads_.end() || it->second.session != r.session_id) {
        return err(r, ErrorCode::upload_mismatch,
                   fmt::format("no upload '{}' for session {} (expired after 10 min, or the "
                               "daemon restarted): send the file again",
                               r.upload_id, r.session_id));
      }
      const std::string& bytes = it->second.bytes;
      if (static_cast<std::int64_t>(bytes.size()) != r.length) {
        return err(r, ErrorCode::upload_mismatch,
                   fmt::format("upload '{}' holds {} bytes, the file has {}", r.upload_id,
                               bytes.size(), r.length));
      }
      if (const auto digest = sha256_hex(bytes); digest != r.sha256) {
        return err(r, ErrorCode::upload_mismatch,
                   fmt::format("upload '{}': sha256 {} is not the file's {}", r.upload_id, digest,
                               r.sha256));
      }
      SlowRequest q = slow(r, peer, *lane);
      q.file_content = std::move(it->second.bytes);
      uploads_.erase(it);
      return q;
    }
    if (r.method == Method::calib_apply && r.session_ids.empty()) {
      // Checked here, so that a document the pipeline cannot use never reaches storage.
      if (auto check = from_stored(r.calibration); !check) {
        return err(r, ErrorCode::calibration_rejected, check.error().message);
      }
    }
    return slow(r, peer, *lane);
  }
  switch (r.method) {
    case Method::status:
      return status(r, clients);
    case Method::sensors:
      return sensors(r);
    case Method::latest: {
      json a = json::array();
      for (const auto& v : runtime_.sensors()) {
        if ((r.sensor.empty() || v.id == r.sensor) && v.latest) {
          a.push_back(sample_to_json(*v.latest));
        }
      }
      return ok(r, {{"samples", a}});
    }
    case Method::tower:
      return tower(r);
    case Method::calib_session_upload:
      return upload(r);
    case Method::watch:
      return ok(
          r, {{"watching", true}, {"sensor", r.sensor.empty() ? json(nullptr) : json(r.sensor)}});
    case Method::alarms:
      return alarms_reply(r, runtime_);
    default:
      break;
  }
  return err(r, ErrorCode::internal, "unhandled method");
}

SlowRequest RequestHandler::slow(const protocol::Request& r, const PeerCredentials& peer,
                                 Lane lane) {
  SlowRequest q;
  q.request = r;
  q.lane = lane;
  q.peer = peer.describe();
  q.storage_wait = storage_wait_;
  const auto& cfg = runtime_.config();
  q.db_path = cfg.storage.path;
  for (const auto& s : cfg.sensors) q.sensor_ids.push_back(s.id);
  switch (r.method) {
    case protocol::Method::latest:
      for (const auto& v : runtime_.sensors()) {
        if (r.sensor.empty() || v.id == r.sensor) q.latest.emplace_back(v.id, v.latest);
      }
      break;
    case protocol::Method::calib_show:
      for (const auto& v : runtime_.sensors()) q.pipeline_calibration_ids[v.id] = v.calibration_id;
      break;
    case protocol::Method::events:
      q.unstored_events = runtime_.writer().unstored_events();
      break;
    case protocol::Method::calib_rollback:
      q.stored = runtime_.writer().rollback_calibration(r.sensor, q.peer, r.rollback_to);
      break;
    case protocol::Method::calib_session_start:
      q.at_utc_ns = utc_ns();
      q.stored = runtime_.writer().open_session(r.sensor, r.label, q.at_utc_ns);
      break;
    case protocol::Method::calib_session_mark:
      q.at_utc_ns = utc_ns();
      q.stored = runtime_.writer().mark_session(r.session_id, q.at_utc_ns, r.label);
      break;
    case protocol::Method::calib_session_stop:
      q.at_utc_ns = utc_ns();
      q.stored_status = runtime_.writer().close_session(r.session_id, q.at_utc_ns);
      break;
    case protocol::Method::calib_session_add:
    case protocol::Method::calib_solve:
    case protocol::Method::calib_apply:
      q.config = std::make_shared<const config::Config>(cfg);
      if (r.method == protocol::Method::calib_apply && !r.session_ids.empty()) break;
      if (r.method == protocol::Method::calib_apply) {
        // Given to the writer now, on the loop: the writer belongs to this thread (reload may
        // replace it), and changes reach storage in the order they arrived.
        q.calibration = r.calibration;
        q.calibration.applied_by = q.peer;
        q.calibration.applied_utc_ns = utc_ns();
        q.stored = runtime_.writer().add_calibration(
            q.calibration, true, r.reason.empty() ? std::string("plumbctl calib apply") : r.reason);
      }
      break;
    default:
      break;
  }
  return q;
}

// A chunk of a job file: appended when it continues the upload exactly (offset = bytes
// received). Bounded: kMaxSessionFileBytes per file, 8 uploads at once, 10 min idle.
std::string RequestHandler::upload(const protocol::Request& r) {
  constexpr std::size_t kMaxUploads = 8;
  constexpr auto kIdle = std::chrono::minutes(10);
  const auto now = std::chrono::steady_clock::now();
  for (auto it = uploads_.begin(); it != uploads_.end();) {
    it = now - it->second.used > kIdle ? uploads_.erase(it) : std::next(it);
  }
  std::string id = r.upload_id;
  if (id.empty()) {
    if (r.offset != 0) {
      return err(r, ErrorCode::upload_mismatch, "the first chunk (no 'upload' id) has offset 0");
    }
    if (uploads_.size() >= kMaxUploads) {
      return err(r, ErrorCode::busy,
                 fmt::format("{} uploads are in progress; try again shortly", kMaxUploads));
    }
    id = fmt::format("u{}-{}", ++upload_serial_, utc_ns() % 1'000'000'007);
    uploads_[id] = Upload{r.session_id, {}, now};
  }
  const auto it = uploads_.find(id);
  if (it == uploads_.end() || it->second.session != r.session_id) {
    return err(r, ErrorCode::upload_mismatch,
               fmt::format("no upload '{}' for session {} (expired after 10 min?): start again "
                           "at offset 0 without an 'upload' id",
                           id, r.session_id));
  }
  Upload& u = it->second;
  if (static_cast<std::size_t>(r.offset) != u.bytes.size()) {
    return err(r, ErrorCode::upload_mismatch,
               fmt::format("chunk at offset {}, but upload '{}' has {} bytes: send from there",
                           r.offset, id, u.bytes.size()));
  }
  if (u.bytes.size() + r.data.size() > protocol::kMaxSessionFileBytes) {
    uploads_.erase(it);
    return err(r, ErrorCode::invalid_params,
               fmt::format("a job file is at most {} bytes", protocol::kMaxSessionFileBytes));
  }
  u.bytes += r.data;
  u.used = now;
  return ok(r, {{"upload", id}, {"session", r.session_id}, {"received", u.bytes.size()}});
}

std::string RequestHandler::status(const protocol::Request& r, std::size_t clients) {
  const auto h = runtime_.health();
  json j;
  j["daemon"] = {{"pid", getpid()},
                 {"protocol", protocol::kProtocolVersion},
                 {"version", plumb::kVersion},
                 {"commit", plumb::kGitCommit},
                 {"started_utc_ns", started_utc_ns_},
                 {"started_utc", iso(started_utc_ns_)},
                 {"config", runtime_.config().source},
                 {"clients", clients}};
  j["tower"] = runtime_.config().tower.id;
  j["health"] = {
      {"summary", h.summary()},
      {"sensors", h.sensors},
      {"ok", h.ok},
      {"degraded", h.degraded},
      {"faulted", h.faulted},
      {"samples_accepted", h.samples_accepted},
      {"samples_committed", h.samples_committed},
      {"samples_dropped", h.samples_dropped},
      {"storage_state", h.storage_state},
      {"storage_error", h.storage_error},
      {"scheduler_alive", h.scheduler_alive},
      {"writer_alive", h.writer_alive},
      {"uncalibrated_after_recovery", h.uncalibrated_after_recovery},
      {"clock_synchronised", !h.clock_unsynchronised},
      {"clock_unsynchronised_since_utc_ns",
       h.clock_unsynchronised ? json(h.clock_unsynchronised_since_utc_ns) : json(nullptr)}};
  if (h.recovery) {
    const auto& rec = *h.recovery;
    j["health"]["storage_recovery"] = {
        {"moved_aside", rec.moved_aside.string()},
        {"corruption", rec.corruption},
        {"restored_from",
         rec.restored_from.empty() ? json(nullptr) : json(rec.restored_from.string())},
        {"calibrations_restored", rec.calibrations_restored},
        {"activations_restored", rec.activations_restored},
        {"unrestored_sensors", rec.unrestored_sensors},
        {"problem", rec.problem}};
  } else {
    j["health"]["storage_recovery"] = nullptr;
  }
  j["flash"] = {{"write_bytes", h.write_bytes},
                {"write_bytes_per_day", h.write_bytes_per_day},
                {"card_endurance_tbw", runtime_.config().storage.card_endurance_tbw},
                {"card_life_years", h.card_life_years}};
  // Memory (issue 17 item 10): the resident set, and SQLite's heap against its bound
  // (docs/storage.md "Memory"), the part that grows with the database until the bound.
  // The MQTT uplink (docs/uplink.md "Status"); state "disabled" without an [uplink] section.
  const auto u = runtime_.uplink_status().get();
  j["uplink"] = {{"state", u.state},
                 {"broker", u.broker},
                 {"cursor_utc_ns", u.cursor_utc_ns},
                 {"backlog_samples", u.backlog_samples},
                 {"sent", u.sent},
                 {"acked", u.acked},
                 {"in_flight", u.in_flight},
                 {"connects", u.connects},
                 {"last_error", u.last_error},
                 {"next_attempt_utc_ns", u.next_attempt_utc_ns}};
  j["memory"] = {{"rss_kb", resident_kb()},
                 {"sqlite_heap_bytes", sqlite3_memory_used()},
                 {"sqlite_heap_limit_bytes", sqlite3_soft_heap_limit64(-1)}};
  j["alarms"] = alarm_counts_json(runtime_);  // docs/alarms.md
  // Issue 13: the access set-up's problems and the last reload's outcome (docs/protocol.md).
  j["warnings"] = access_warnings_;
  const auto& reload = runtime_.last_reload();
  j["last_reload"] = reload ? json::parse(reload_outcome_json(*reload)) : json(nullptr);
  return ok(r, j);
}

std::string RequestHandler::sensors(const protocol::Request& r) {
  json a = json::array();
  for (const auto& v : runtime_.sensors()) {
    json s = {{"id", v.id},
              {"bus", v.bus},
              {"level", v.level},
              {"state", v.state},
              {"last_error", v.last_error},
              {"calibration_id", v.calibration_id},
              {"uncalibrated_after_recovery", v.uncalibrated_after_recovery},
              {"readings", v.readings},
              {"failures", v.failures}};
    if (v.latest) {
      s["latest_utc_ns"] = v.latest->time.utc_ns;
      s["latest_utc"] = iso(v.latest->time.utc_ns);
    } else {
      s["latest_utc_ns"] = nullptr;
      s["latest_utc"] = nullptr;
    }
    a.push_back(std::move(s));
  }
  return ok(r, {{"sensors", a}});
}

std::string RequestHandler::tower(const protocol::Request& r) {
  const auto snap = runtime_.tower();
  if (!snap) {
    return err(r, ErrorCode::unavailable,
               "no tower values yet: every level needs a fresh good reading");
  }
  return ok(r, tower_snapshot_json(*snap, runtime_.config().tower));
}

// ---- worker side: from the SlowRequest and the worker's read connection only.

namespace {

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
      // In slices, so that a stopping daemon does not wait out the whole storage_wait.
      const auto deadline = std::chrono::steady_clock::now() + q.storage_wait;
      while (q.stored.wait_for(std::chrono::milliseconds(50)) != std::future_status::ready) {
        if (stopping.load() || std::chrono::steady_clock::now() >= deadline) {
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
