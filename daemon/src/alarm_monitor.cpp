// SPDX-License-Identifier: Apache-2.0
// The daemon's side of the alarms: feeding, storing, announcing (alarm_monitor.hpp).
#include "alarm_monitor.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <nlohmann/json.hpp>

#include "plumb/model/tower.hpp"
#include "plumb/storage/reader.hpp"
#include "plumb/time.hpp"

namespace plumb::daemon {
namespace {

using json = nlohmann::json;
// Evaluations at most this often while values stream in (the tower snapshot comes once a
// second; a burst of readings between snapshots changes only the disagreements).
constexpr Nanos kMinEvalInterval = std::chrono::milliseconds(200);

Nanos max_sample_age(const config::Config& cfg) {
  std::int64_t max_interval_ms = 1000;
  for (const auto& s : cfg.sensors) max_interval_ms = std::max(max_interval_ms, s.poll_interval_ms);
  return 3 * Millis(max_interval_ms);  // as the tower snapshot's freshness (runtime.cpp)
}

}  // namespace

AlarmMonitor::AlarmMonitor(const config::Config& cfg, MonoTime now,
                           std::function<void(storage::Event)> emit)
    : emit_(std::move(emit)) {
  build(cfg, now);
  hook_ = make_hook(cfg.alarm_hook);
}

AlarmMonitor::~AlarmMonitor() {
  std::unique_ptr<AlarmHook> hook;
  {
    std::lock_guard lk(mu_);
    hook = std::move(hook_);
  }
  hook.reset();  // outside the lock: its worker may be reporting through emit_
}

void AlarmMonitor::build(const config::Config& cfg, MonoTime now) {
  std::vector<std::string> order;
  for (const auto& l : cfg.levels) order.push_back(l.name);  // sorted bottom up (config.cpp)
  engine_ = std::make_unique<alarms::Engine>(cfg.alarms, order);
  for (const auto& s : cfg.sensors) engine_->watch_sensor(s.id, now);
  max_age_ = max_sample_age(cfg);
}

void AlarmMonitor::load(const std::filesystem::path& db_path, const config::Config& cfg) {
  if (cfg.alarms.empty()) return;
  auto reader = storage::Reader::open(db_path);
  if (!reader) {
    spdlog::error("alarms: cannot read their stored states from {} ({}): they start as ok",
                  db_path.string(), reader.error().message);
    return;
  }
  auto rows = reader->alarm_states();
  if (!rows) {
    spdlog::error("alarms: cannot read their stored states ({}): they start as ok",
                  rows.error().message);
  } else {
    std::lock_guard lk(mu_);
    for (const auto& row : *rows) {
      const auto it = std::find_if(cfg.alarms.begin(), cfg.alarms.end(),
                                   [&](const alarms::AlarmSpec& a) { return a.id == row.id; });
      if (it == cfg.alarms.end() || row.kind != alarms::to_string(it->kind)) continue;
      if (auto st = alarm_status_of(row)) {
        engine_->restore(row.id, *st);
        if (st->severity != alarms::Severity::ok) {
          spdlog::warn("alarm {}: {} since {} (stored state, restored)", row.id,
                       alarms::to_string(st->state()), storage::format_utc_ns(st->since_utc_ns));
        }
      }
    }
  }
  auto ref = reader->tower_reference(cfg.tower.id);
  if (!ref) {
    spdlog::error("alarms: cannot read the tower's reference epoch ({})", ref.error().message);
    return;
  }
  set_reference(*ref, cfg);
}

void AlarmMonitor::reconfigure(const config::Config& cfg, MonoTime now) {
  // The stored rows, for alarms the reload adds (docs/alarms.md "Restart"): read before the
  // lock, a small table.
  std::vector<storage::AlarmStateRow> stored;
  if (!cfg.alarms.empty()) {
    if (auto reader = storage::Reader::open(cfg.storage.path)) {
      if (auto rows = reader->alarm_states()) {
        stored = std::move(*rows);
      } else {
        spdlog::error(
            "alarms: cannot read their stored states ({}): alarms added by the "
            "reload start as ok",
            rows.error().message);
      }
    } else {
      spdlog::error(
          "alarms: cannot read their stored states from {} ({}): alarms added by "
          "the reload start as ok",
          cfg.storage.path, reader.error().message);
    }
  }
  std::unique_ptr<AlarmHook> old_hook;
  {
    std::lock_guard lk(mu_);
    const auto before = engine_->list();
    std::vector<std::pair<alarms::AlarmSpec, alarms::AlarmStatus>> kept;
    kept.reserve(before.size());
    for (const auto& v : before) kept.emplace_back(*v.spec, v.status);
    build(cfg, now);
    std::vector<std::string> restored;
    for (const auto& k : kept) {
      const auto it = std::find_if(cfg.alarms.begin(), cfg.alarms.end(),
                                   [&](const alarms::AlarmSpec& a) { return a.id == k.first.id; });
      if (it != cfg.alarms.end() && it->kind == k.first.kind) {
        engine_->restore(k.first.id, k.second);
        restored.push_back(k.first.id);
      }
    }
    // An alarm the reload adds goes on from its stored row when there is one of its id and
    // kind (an alarm configured before, removed, added back), as at start: not raised again
    // while it still holds; it clears with its hysteresis and persistence. Else it is ok.
    for (const auto& row : stored) {
      if (std::find(restored.begin(), restored.end(), row.id) != restored.end()) continue;
      const auto it = std::find_if(cfg.alarms.begin(), cfg.alarms.end(),
                                   [&](const alarms::AlarmSpec& a) { return a.id == row.id; });
      if (it == cfg.alarms.end() || row.kind != alarms::to_string(it->kind)) continue;
      if (auto st = alarm_status_of(row)) {
        engine_->restore(row.id, *st);
        spdlog::info("alarm {}: added by the reload, goes on from its stored state {}", row.id,
                     alarms::to_string(st->state()));
      }
    }
    apply_reference_locked(cfg);
    const auto& h = cfg.alarm_hook;
    if (!hook_ || hook_->settings().command != h.command || hook_->settings().queue != h.queue ||
        hook_->settings().timeout_s != h.timeout_s) {
      old_hook = std::move(hook_);
    }
  }
  old_hook.reset();  // waits for a running program, outside the lock
  std::lock_guard lk(mu_);
  if (!hook_) hook_ = make_hook(cfg.alarm_hook);
}

std::unique_ptr<AlarmHook> AlarmMonitor::make_hook(const alarms::HookSettings& settings) {
  if (settings.command.empty()) return nullptr;
  auto emit = emit_;
  return std::make_unique<AlarmHook>(settings,
                                     [emit](const std::string& id, const std::string& message) {
                                       spdlog::error("alarm {}: {}", id, message);
                                       storage::Event e;
                                       e.time = now();
                                       e.kind = storage::EventKind::alarm_hook_failed;
                                       e.detail = json{{"id", id}, {"message", message}}.dump();
                                       emit(std::move(e));
                                     });
}

void AlarmMonitor::set_reference(const std::optional<storage::TowerReference>& ref,
                                 const config::Config& cfg) {
  std::lock_guard lk(mu_);
  reference_ = ref;
  apply_reference_locked(cfg);
}

void AlarmMonitor::apply_reference_locked(const config::Config& cfg) {
  if (!reference_) {
    engine_->set_reference(std::nullopt);
    return;
  }
  // The reference's axis tilts integrated with the current heights, tower and base
  // (conventions.md §5 "Change since a reference epoch"), as `tower --since reference` does.
  std::vector<model::LevelSlope> slopes;
  alarms::TowerValues tv;
  if (reference_->levels.size() != cfg.levels.size()) {
    spdlog::warn(
        "alarms: the tower reference {} has {} levels, the tower {}: alarms against "
        "the reference are not evaluated until a new reference is set",
        reference_->id, reference_->levels.size(), cfg.levels.size());
    engine_->set_reference(std::nullopt);
    return;
  }
  for (std::size_t k = 0; k < cfg.levels.size(); ++k) {
    const auto& l = reference_->levels[k];
    auto s = model::slope_from_tilt({cfg.levels[k].height_m, l.xt_deg, l.yt_deg});
    if (!s) {
      engine_->set_reference(std::nullopt);
      return;
    }
    slopes.push_back(*s);
    tv.levels.push_back({cfg.levels[k].name, cfg.levels[k].height_m, l.xt_deg, l.yt_deg, 0, 0});
  }
  auto prof = model::tower_profile(slopes, cfg.tower.height_m, cfg.tower.x_azimuth_deg,
                                   base_segment(cfg.tower.base));
  if (!prof) {
    engine_->set_reference(std::nullopt);
    return;
  }
  for (std::size_t k = 0; k < tv.levels.size(); ++k) {
    tv.levels[k].dx_t_m = prof->at_levels[k].dx_t_m;
    tv.levels[k].dy_t_m = prof->at_levels[k].dy_t_m;
  }
  tv.top_dx_t_m = prof->top.dx_t_m;
  tv.top_dy_t_m = prof->top.dy_t_m;
  engine_->set_reference(std::move(tv));
}

bool AlarmMonitor::has_reference() const {
  std::lock_guard lk(mu_);
  return engine_->has_reference();
}

void AlarmMonitor::on_sample(const storage::Sample& sample, MonoTime t) {
  std::lock_guard lk(mu_);
  if (engine_->specs().empty()) return;
  std::optional<alarms::Vec2> v;
  if (sample.corrected) v = alarms::Vec2{sample.corrected->xt_deg, sample.corrected->yt_deg};
  engine_->on_sample(sample.sensor_id, t, v);
  fresh_values_ = true;
}

void AlarmMonitor::on_tower(const TowerSnapshot& snap, MonoTime t) {
  std::lock_guard lk(mu_);
  if (engine_->specs().empty()) return;
  alarms::TowerValues tv;
  for (std::size_t k = 0; k < snap.levels.size(); ++k) {
    const auto& l = snap.levels[k];
    alarms::LevelValues lv{l.level, l.height_m, l.xt_deg, l.yt_deg, 0.0, 0.0};
    if (k < snap.at_levels.size()) {
      lv.dx_t_m = snap.at_levels[k].dx_t_m;
      lv.dy_t_m = snap.at_levels[k].dy_t_m;
    }
    tv.levels.push_back(std::move(lv));
  }
  tv.top_dx_t_m = snap.top.dx_t_m;
  tv.top_dy_t_m = snap.top.dy_t_m;
  engine_->on_tower(t, tv);
  fresh_values_ = true;
}

bool AlarmMonitor::wants_tower() const {
  std::lock_guard lk(mu_);
  const auto& s = engine_->specs();
  return std::any_of(s.begin(), s.end(),
                     [](const alarms::AlarmSpec& a) { return alarms::is_structural(a.kind); });
}

std::optional<MonoTime> AlarmMonitor::deadline(MonoTime now) const {
  std::lock_guard lk(mu_);
  return engine_->next_deadline(now);
}

void AlarmMonitor::evaluate(MonoTime now, storage::Writer& writer) {
  std::lock_guard lk(mu_);
  if (engine_->specs().empty()) return;
  const auto next = engine_->next_deadline(last_eval_);
  const bool due = next && *next <= now;
  if (!due && !(fresh_values_ && now - last_eval_ >= kMinEvalInterval)) return;
  fresh_values_ = false;
  last_eval_ = now;
  for (const auto& ev : engine_->evaluate(now, utc_ns(), max_age_)) (void)record(ev, writer);
}

std::future<storage::SqlStatus> AlarmMonitor::record(const alarms::AlarmEvent& ev,
                                                     storage::Writer& writer) {
  // Called with mu_ held.
  const alarms::AlarmSpec& spec = *ev.spec;
  alarms::AlarmStatus status;
  double limit = 0.0;
  for (const auto& v : engine_->list()) {
    if (v.spec == ev.spec) {
      status = v.status;
      limit = v.limit;
    }
  }
  const auto& c = ev.change;
  const auto log_level =
      c.kind == alarms::ChangeKind::raised ? spdlog::level::warn : spdlog::level::info;
  spdlog::log(log_level, "alarm {} ({}): {} -> {}, value {:.6g} {} (limit {:.6g})", spec.id,
              alarms::to_string(spec.kind), alarms::to_string(c.previous),
              alarms::to_string(c.state), c.value, alarms::unit_of(spec.kind), c.limit);
  storage::Event e;
  e.time = now();
  e.kind = alarm_event_kind(c.kind);
  e.sensor_id = spec.kind == alarms::Kind::silent ? spec.sensors.at(0) : std::string();
  e.detail = alarm_event_detail(spec, c, status);
  auto stored = writer.save_alarm_state(alarm_state_row(spec, status, c, limit),
                                        std::move(e));  // committed at once
  if (hook_) hook_->push(alarm_hook_run(spec, c));
  return stored;
}

Result<AlarmAck> AlarmMonitor::acknowledge(const std::string& id, const std::string& who,
                                           const std::string& reason, storage::Writer& writer) {
  std::lock_guard lk(mu_);
  auto ev = engine_->acknowledge(id, utc_ns(), who, reason);
  if (!ev) return unexpected(std::move(ev).error());
  auto stored = record(*ev, writer);
  for (const auto& v : engine_->list()) {
    if (v.spec->id == id)
      return AlarmAck{AlarmRow{*v.spec, v.status, v.limit, v.suspect}, std::move(stored)};
  }
  return fail(Errc::internal, "acknowledged alarm vanished");
}

std::vector<AlarmRow> AlarmMonitor::list() const {
  std::lock_guard lk(mu_);
  std::vector<AlarmRow> out;
  for (const auto& v : engine_->list()) out.push_back({*v.spec, v.status, v.limit, v.suspect});
  return out;
}

alarms::Counts AlarmMonitor::counts() const {
  std::lock_guard lk(mu_);
  return engine_->counts();
}

bool AlarmMonitor::hook_idle_within(std::int64_t timeout_ms) {
  AlarmHook* h = nullptr;
  {
    std::lock_guard lk(mu_);
    h = hook_.get();
  }
  return h == nullptr || h->idle_within(timeout_ms);
}

}  // namespace plumb::daemon
