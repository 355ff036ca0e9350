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
#include "reply_json.hpp"
#include "sample_json.hpp"
#include "tower_reference.hpp"

namespace plumb::daemon {

using namespace reply;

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

}  // namespace plumb::daemon
