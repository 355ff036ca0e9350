// SPDX-License-Identifier: Apache-2.0
// The tower's change since a reference epoch (tower_reference.hpp; docs/conventions.md §5
// "Change since a reference epoch", docs/protocol.md "Tower reference epochs").
#include "tower_reference.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <future>
#include <variant>
#include <vector>

#include "plumb/daemon/runtime.hpp"
#include "plumb/model/tower.hpp"
#include "plumb/time.hpp"
#include "reply_json.hpp"
#include "writer_wait.hpp"

namespace plumb::daemon {
namespace {

using json = nlohmann::json;
using protocol::ErrorCode;
using protocol::Method;

using reply::err;
using reply::iso;
using reply::ok;

json displacement_json(const model::Displacement& d) {
  return {{"dx_t_m", d.dx_t_m}, {"dy_t_m", d.dy_t_m}, {"dn_m", d.dn_m}, {"de_m", d.de_m}};
}

json reference_json(const storage::TowerReference& ref) {
  return {{"reference_id", ref.id == 0 ? json(nullptr) : json(ref.id)},
          {"epoch_utc_ns", ref.epoch_utc_ns},
          {"epoch_utc", iso(ref.epoch_utc_ns)},
          {"values_utc_ns", ref.values_utc_ns},
          {"values_utc", iso(ref.values_utc_ns)},
          {"set_by", ref.id == 0 ? json(nullptr) : json(ref.set_by)},
          {"set_utc_ns", ref.id == 0 ? json(nullptr) : json(ref.set_utc_ns)},
          {"set_utc", ref.id == 0 ? json(nullptr) : iso(ref.set_utc_ns)}};
}

// The levels of one epoch (numbered 1..n, bottom up) with the configured heights: the two
// epochs are integrated with the current heights, tower and base (conventions.md §5).
Result<std::vector<model::LevelAxisTilt>> with_heights(
    const std::vector<storage::TowerLevelTilt>& levels, const config::Config& cfg,
    const char* which) {
  if (levels.size() != cfg.levels.size()) {
    return fail(Errc::invalid_argument,
                fmt::format("the {} has {} levels, the tower {} now: set a new reference "
                            "(plumbctl tower set-reference)",
                            which, levels.size(), cfg.levels.size()));
  }
  std::vector<model::LevelAxisTilt> out;
  for (std::size_t k = 0; k < levels.size(); ++k) {
    if (levels[k].level != static_cast<int>(k + 1)) {
      return fail(Errc::invalid_argument, fmt::format("the {} lacks level {}", which, k + 1));
    }
    out.push_back({cfg.levels[k].height_m, levels[k].xt_deg, levels[k].yt_deg});
  }
  return out;
}

// {"base", "levels": [{level, height_m, dxt_deg, dyt_deg}], "top": {...}} of now - reference.
Result<json> change_json(const std::vector<storage::TowerLevelTilt>& now,
                         const storage::TowerReference& ref, const config::Config& cfg) {
  auto a = with_heights(now, cfg, "epoch");
  if (!a) return unexpected(a.error());
  auto b = with_heights(ref.levels, cfg, "reference");
  if (!b) return unexpected(b.error());
  const auto base = base_segment(cfg.tower.base);
  auto c = model::tower_change(*a, *b, cfg.tower.height_m, cfg.tower.x_azimuth_deg, base);
  if (!c) return unexpected(c.error());
  json levels = json::array();
  for (std::size_t k = 0; k < c->levels.size(); ++k) {
    levels.push_back({{"level", cfg.levels[k].name},
                      {"height_m", c->levels[k].height_m},
                      {"dxt_deg", c->levels[k].dxt_deg},
                      {"dyt_deg", c->levels[k].dyt_deg},
                      {"xt_ref_deg", ref.levels[k].xt_deg},
                      {"yt_ref_deg", ref.levels[k].yt_deg},
                      {"displacement", displacement_json(c->at_levels[k])}});
  }
  return json{
      {"base", model::to_string(base)}, {"levels", levels}, {"top", displacement_json(c->top)}};
}

// The reference epoch a request asks for: the stored reference, or the stored values
// nearest a time. An error reply when there is none.
std::variant<storage::TowerReference, std::string> resolve_since(const SlowRequest& q,
                                                                 storage::Reader* rd) {
  const auto& r = q.request;
  const std::string& tower = q.config->tower.id;
  if (rd == nullptr) return err(r, ErrorCode::storage_error, "the database cannot be opened");
  if (r.since_reference) {
    auto ref = rd->tower_reference(tower);
    if (!ref) return err(r, ErrorCode::storage_error, ref.error().message);
    if (!*ref) {
      return err(r, ErrorCode::not_found,
                 fmt::format("tower {} has no reference epoch: set one with plumbctl tower "
                             "set-reference [TIME] (admin)",
                             tower));
    }
    return std::move(**ref);
  }
  const std::int64_t at = *r.since_utc_ns;
  auto near = rd->tower_values_near(tower, at, protocol::kTowerValuesToleranceNs);
  if (!near) return err(r, ErrorCode::storage_error, near.error().message);
  if (!*near) {
    return err(
        r, ErrorCode::not_found,
        fmt::format("no stored tower values of tower {} within {} s of {}", tower,
                    protocol::kTowerValuesToleranceNs / kNsPerS, storage::format_utc_ns(at)));
  }
  return std::move(**near);
}

std::string tower_since(const SlowRequest& q, storage::Reader* rd) {
  const auto& r = q.request;
  if (!q.tower_snapshot) {
    return err(r, ErrorCode::unavailable,
               "no tower values yet: every level needs a fresh good reading");
  }
  auto ref = resolve_since(q, rd);
  if (auto* e = std::get_if<std::string>(&ref)) return *e;
  const auto& reference = std::get<storage::TowerReference>(ref);
  const TowerSnapshot& snap = *q.tower_snapshot;
  std::vector<storage::TowerLevelTilt> now;
  for (std::size_t k = 0; k < snap.levels.size(); ++k)
    now.push_back({static_cast<int>(k + 1), snap.levels[k].xt_deg, snap.levels[k].yt_deg});
  auto change = change_json(now, reference, *q.config);
  if (!change) return err(r, ErrorCode::unavailable, change.error().message);
  json j = tower_snapshot_json(snap, q.config->tower);
  j["since"] = reference_json(reference);
  j["change"] = std::move(*change);
  return ok(r, j);
}

std::string tower_history(const SlowRequest& q, storage::Reader* rd) {
  const auto& r = q.request;
  auto ref = resolve_since(q, rd);
  if (auto* e = std::get_if<std::string>(&ref)) return *e;
  const auto& reference = std::get<storage::TowerReference>(ref);
  const std::int64_t span = r.to_utc_ns - r.from_utc_ns;
  const std::int64_t step = std::max<std::int64_t>(1, (span + r.points - 1) / r.points);
  auto buckets = rd->tower_buckets(q.config->tower.id, r.from_utc_ns, r.to_utc_ns, step);
  if (!buckets) return err(r, ErrorCode::storage_error, buckets.error().message);
  json points = json::array();
  std::int64_t skipped = 0;
  for (const auto& b : *buckets) {
    auto change = change_json(b.levels, reference, *q.config);
    if (!change) {  // levels unlike the reference's (the configuration changed)
      ++skipped;
      continue;
    }
    json levels = json::array();
    for (std::size_t k = 0; k < b.levels.size(); ++k) {
      const auto& c = (*change)["levels"][k];
      levels.push_back({{"level", c["level"]},
                        {"xt_deg", b.levels[k].xt_deg},
                        {"yt_deg", b.levels[k].yt_deg},
                        {"dxt_deg", c["dxt_deg"]},
                        {"dyt_deg", c["dyt_deg"]}});
    }
    points.push_back({{"utc_ns", b.start_utc_ns},
                      {"utc", iso(b.start_utc_ns)},
                      {"count", b.count},
                      {"levels", levels},
                      {"top_change", (*change)["top"]}});
  }
  return ok(r, {{"tower", q.config->tower.id},
                {"base", model::to_string(base_segment(q.config->tower.base))},
                {"since", reference_json(reference)},
                {"from_utc_ns", r.from_utc_ns},
                {"to_utc_ns", r.to_utc_ns},
                {"step_ns", step},
                {"skipped", skipped},
                {"points", points}});
}

std::string set_reference(SlowRequest& q, const std::atomic<bool>& stopping) {
  const auto& r = q.request;
  auto& f = q.stored_reference;
  if (!f.valid()) return err(r, ErrorCode::internal, "no storage command");
  if (!wait_writer(f, q, stopping)) {
    return err(r, ErrorCode::storage_timeout,
               fmt::format("storage did not answer within {:g} s (disk stalled?); the reference "
                           "is set when it does (check plumbctl events --kind tower_reference)",
                           std::chrono::duration<double>(q.storage_wait).count()));
  }
  auto ref = f.get();
  if (!ref) {
    if ((ref.error().code & 0xff) == SQLITE_NOTFOUND)
      return err(r, ErrorCode::not_found, ref.error().message);
    return err(r, ErrorCode::storage_error, ref.error().message);
  }
  spdlog::info("tower {}: reference {} set by {} (epoch {}, stored values of {})", ref->tower_id,
               ref->id, ref->set_by, storage::format_utc_ns(ref->epoch_utc_ns),
               storage::format_utc_ns(ref->values_utc_ns));
  json levels = json::array();
  for (std::size_t k = 0; k < ref->levels.size(); ++k) {
    const auto& l = ref->levels[k];
    const bool named = k < q.config->levels.size();
    levels.push_back({{"level", named ? json(q.config->levels[k].name) : json(l.level)},
                      {"xt_deg", l.xt_deg},
                      {"yt_deg", l.yt_deg}});
  }
  json j = reference_json(*ref);
  j["tower"] = ref->tower_id;
  j["base"] = model::to_string(base_segment(q.config->tower.base));
  j["levels"] = levels;
  return ok(r, j);
}

}  // namespace

bool is_tower_change_request(const protocol::Request& r) noexcept {
  return r.method == Method::tower_set_reference || r.method == Method::tower_history ||
         (r.method == Method::tower && (r.since_reference || r.since_utc_ns));
}

json tower_snapshot_json(const TowerSnapshot& snap, const config::Tower& tower) {
  json levels = json::array();
  for (std::size_t i = 0; i < snap.levels.size(); ++i) {
    const auto& l = snap.levels[i];
    json j = {{"level", l.level},    {"height_m", l.height_m}, {"xt_deg", l.xt_deg},
              {"yt_deg", l.yt_deg},  {"slope_xt", l.slope_xt}, {"slope_yt", l.slope_yt},
              {"sensors", l.sensors}};
    if (i < snap.at_levels.size()) j["displacement"] = displacement_json(snap.at_levels[i]);
    levels.push_back(std::move(j));
  }
  return {{"tower", tower.id},
          {"height_m", tower.height_m},
          {"utc_ns", snap.utc_ns},
          {"utc", iso(snap.utc_ns)},
          {"levels", levels},
          {"top", displacement_json(snap.top)},
          {"bracket_offset", snap.bracket_offset_known ? "known" : "unknown"},
          {"base", model::to_string(snap.base)}};
}

std::optional<std::string> prepare_tower_change(SlowRequest& q, Runtime& runtime) {
  const auto& r = q.request;
  const auto& cfg = runtime.config();
  q.config = std::make_shared<const config::Config>(cfg);
  q.tower_snapshot = runtime.tower();
  if (r.method != Method::tower_set_reference) return std::nullopt;
  std::int64_t epoch = 0;
  if (r.at_utc_ns) {
    epoch = *r.at_utc_ns;
  } else {
    // Now: the live snapshot is stored first (its rows reach the writer before the command),
    // so the reference is the tower as it is, not the last stored minute.
    if (!q.tower_snapshot) {
      return err(r, ErrorCode::unavailable,
                 "no tower values yet: every level needs a fresh good reading (or give a time)");
    }
    for (auto& row : tower_rows(cfg.tower.id, *q.tower_snapshot)) {
      if (!runtime.writer().enqueue(std::move(row))) {
        return err(r, ErrorCode::busy, "the storage queue is full; try again shortly");
      }
    }
    epoch = q.tower_snapshot->utc_ns;
  }
  q.stored_reference = runtime.writer().set_tower_reference(
      cfg.tower.id, epoch, protocol::kTowerValuesToleranceNs, q.peer);
  return std::nullopt;
}

std::optional<std::string> answer_tower_change(SlowRequest& q, storage::Reader* reader,
                                               const std::atomic<bool>& stopping) {
  if (!is_tower_change_request(q.request)) return std::nullopt;
  switch (q.request.method) {
    case Method::tower_set_reference:
      return set_reference(q, stopping);
    case Method::tower_history:
      return tower_history(q, reader);
    default:
      return tower_since(q, reader);
  }
}

}  // namespace plumb::daemon
