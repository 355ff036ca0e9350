// SPDX-License-Identifier: Apache-2.0
// `alarms`, `alarms.ack` and status's alarm counts (alarm_requests.hpp).
#include "alarm_requests.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <future>

#include "alarm_monitor.hpp"
#include "plumb/daemon/runtime.hpp"
#include "plumb/storage/types.hpp"
#include "reply_json.hpp"
#include "writer_wait.hpp"

namespace plumb::daemon {
namespace {

using json = nlohmann::json;

json opt(const std::optional<double>& v) { return v ? json(*v) : json(nullptr); }

json row_json(const AlarmRow& a) {
  const auto& s = a.spec;
  const auto& st = a.status;
  const alarms::State state = st.state();
  json j = {{"id", s.id},
            {"kind", alarms::to_string(s.kind)},
            {"state", alarms::to_string(state)},
            {"active", state != alarms::State::ok},
            {"value", opt(st.value)},
            {"limit", a.limit},
            {"warn_limit", opt(s.warn_limit)},
            {"alarm_limit", opt(s.alarm_limit)},
            {"unit", alarms::unit_of(s.kind)},
            {"since_utc_ns", st.since_utc_ns},
            {"since_utc",
             st.since_utc_ns != 0 ? json(storage::format_utc_ns(st.since_utc_ns)) : json(nullptr)},
            {"hysteresis", s.hysteresis},
            {"persistence_s", s.persistence_s},
            {"suspect", a.suspect}};
  if (alarms::is_structural(s.kind)) {
    j["against"] = alarms::to_string(s.against);
    if (s.kind != alarms::Kind::rate) j["window_s"] = s.window_s;
  }
  if (!s.level.empty()) j["level"] = s.level;
  if (s.kind == alarms::Kind::plumbness) {
    j["from_level"] = s.from_level.empty() ? std::string("base") : s.from_level;
    if (!s.preset.empty()) j["preset"] = s.preset;
  }
  if (s.kind == alarms::Kind::rate) j["rate_window_s"] = s.rate_window_s;
  if (s.kind == alarms::Kind::silent) j["sensor"] = s.sensors.at(0);
  if (s.kind == alarms::Kind::disagreement) j["sensors"] = s.sensors;
  if (st.acknowledged) {
    j["acknowledged_by"] = st.acknowledged_by;
    j["reason"] = st.reason;
  }
  return j;
}

json counts_json(const alarms::Counts& c) {
  return {{"configured", c.configured},
          {"active", c.active},
          {"warn", c.warn},
          {"alarm", c.alarm},
          {"acknowledged", c.acknowledged}};
}

}  // namespace

std::string alarms_reply(const protocol::Request& r, Runtime& runtime) {
  json a = json::array();
  alarms::Counts counts;
  if (AlarmMonitor* m = runtime.alarms()) {
    for (const auto& row : m->list()) a.push_back(row_json(row));
    counts = m->counts();
  }
  json result = {{"alarms", a}, {"counts", counts_json(counts)}};
  return reply::ok(r, result);
}

std::optional<std::string> prepare_alarm_ack(SlowRequest& q, Runtime& runtime) {
  const auto& r = q.request;
  AlarmMonitor* m = runtime.alarms();
  if (m == nullptr)
    return protocol::error_reply(r.id_json, protocol::ErrorCode::unavailable, "stopping");
  auto acked = m->acknowledge(r.alarm_id, q.peer, r.reason, runtime.writer());
  if (!acked) {
    const auto code = acked.error().code == Errc::not_found ? protocol::ErrorCode::not_found
                                                            : protocol::ErrorCode::invalid_params;
    return protocol::error_reply(r.id_json, code,
                                 fmt::format("alarm '{}': {}", r.alarm_id, acked.error().message));
  }
  spdlog::warn("alarm {} acknowledged by {}: {}", r.alarm_id, q.peer, r.reason);
  q.stored_status = std::move(acked->stored);
  q.alarm_row = reply::dump(row_json(acked->row));
  return std::nullopt;
}

std::optional<std::string> answer_alarm_ack(SlowRequest& q, const std::atomic<bool>& stopping) {
  const auto& r = q.request;
  if (r.method != protocol::Method::alarms_ack) return std::nullopt;
  auto& f = q.stored_status;
  if (!f.valid())
    return protocol::error_reply(r.id_json, protocol::ErrorCode::internal, "no storage command");
  if (!wait_writer(f, q, stopping)) {
    return protocol::error_reply(
        r.id_json, protocol::ErrorCode::storage_timeout,
        fmt::format("alarm '{}' is acknowledged, but storage did not store it within {:g} s "
                    "(disk stalled?); it is stored when storage answers (check plumbctl "
                    "events --kind alarm_acknowledged)",
                    r.alarm_id, std::chrono::duration<double>(q.storage_wait).count()));
  }
  if (auto st = f.get(); !st) {
    return protocol::error_reply(
        r.id_json, protocol::ErrorCode::storage_error,
        fmt::format("alarm '{}' is acknowledged until plumbd stops, but storage refused it: {}",
                    r.alarm_id, st.error().message));
  }
  return protocol::ok_reply(r.id_json, q.alarm_row);
}

json alarm_counts_json(Runtime& runtime) {
  AlarmMonitor* m = runtime.alarms();
  return counts_json(m != nullptr ? m->counts() : alarms::Counts{});
}

void alarm_reference_changed(const SlowRequest& q, storage::Reader* reader, Runtime& runtime) {
  AlarmMonitor* m = runtime.alarms();
  if (m == nullptr || reader == nullptr || !q.config) return;
  auto ref = reader->tower_reference(q.config->tower.id);
  if (!ref) {
    spdlog::error(
        "alarms: cannot read the new tower reference ({}); alarms against the "
        "reference use it after the next restart",
        ref.error().message);
    return;
  }
  m->set_reference(*ref, *q.config);
}

}  // namespace plumb::daemon
