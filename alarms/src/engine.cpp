// SPDX-License-Identifier: Apache-2.0
// Every configured alarm of a tower: quantities, smoothing, state machines (engine.hpp).
#include "plumb/alarms/engine.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>

namespace plumb::alarms {
namespace {

constexpr double kRadPerDeg = std::numbers::pi / 180.0;

// Tilt magnitude from axis tilts (conventions.md §5): u = (sin X, sin Y, sqrt(1 - ...)),
// tau = acos(u_z), degrees.
double tilt_magnitude_deg(const Vec2& xy_deg) {
  const double sx = std::sin(xy_deg[0] * kRadPerDeg);
  const double sy = std::sin(xy_deg[1] * kRadPerDeg);
  const double uz2 = 1.0 - sx * sx - sy * sy;
  if (uz2 <= 0.0) return 90.0;
  // asin of the horizontal part is acos(u_z) and keeps its precision for small tilts.
  return std::asin(std::min(1.0, std::sqrt(sx * sx + sy * sy))) / kRadPerDeg;
}

Nanos ns_of(double s) { return Nanos(std::llround(s * 1e9)); }

}  // namespace

struct Engine::Item {
  explicit Item(const AlarmSpec& s)
      : spec(&s), eval(limits_of(s)), mean(ns_of(s.window_s)), rate(ns_of(s.rate_window_s)) {}
  const AlarmSpec* spec;
  Evaluator eval;
  WindowMean mean;
  RateOverWindow rate;
  std::optional<MonoTime> fed;  // disagreement: newest sample time fed
  bool suspect = false;
};

Engine::Engine(std::vector<AlarmSpec> specs, std::vector<std::string> level_order)
    : specs_(std::move(specs)), level_order_(std::move(level_order)) {
  items_.reserve(specs_.size());
  for (const auto& s : specs_) items_.push_back(std::make_unique<Item>(s));
}

Engine::~Engine() = default;

int Engine::level_index(const std::string& name) const {
  const auto it = std::find(level_order_.begin(), level_order_.end(), name);
  return it == level_order_.end() ? -1 : static_cast<int>(it - level_order_.begin());
}

void Engine::restore(const std::string& id, const AlarmStatus& status) {
  for (auto& i : items_) {
    if (i->spec->id == id) i->eval.restore(status);
  }
}

void Engine::set_reference(std::optional<TowerValues> reference) {
  reference_ = std::move(reference);
  for (auto& i : items_) {
    if (i->spec->against == Against::reference) {
      i->mean.clear();
      i->rate.clear();
    }
  }
}

void Engine::watch_sensor(const std::string& sensor, MonoTime t) {
  auto [it, added] = sensors_.try_emplace(sensor);
  if (added) it->second.last = t;
}

void Engine::on_sample(const std::string& sensor, MonoTime t, std::optional<Vec2> xt_yt_deg) {
  auto& s = sensors_[sensor];
  s.last = std::max(s.last, t);
  if (xt_yt_deg) {
    s.xt_yt = xt_yt_deg;
    s.xt_yt_at = t;
  }
}

std::set<std::string> Engine::levels_of(const Item& item) const {
  const AlarmSpec& s = *item.spec;
  std::set<std::string> out;
  switch (s.kind) {
    case Kind::tilt:
    case Kind::rate:
      out.insert(s.level);
      break;
    case Kind::displacement:  // integrates every level (conventions.md §5)
      out.insert(level_order_.begin(), level_order_.end());
      break;
    case Kind::plumbness: {
      // d(upper) - d(lower) integrates the slopes of the levels from lower to upper.
      const int lo = s.from_level.empty() ? 0 : level_index(s.from_level);
      const int hi = level_index(s.level);
      for (int k = std::max(0, lo); k <= hi; ++k)
        out.insert(level_order_[static_cast<std::size_t>(k)]);
      break;
    }
    case Kind::disagreement:
    case Kind::silent:
      break;
  }
  return out;
}

std::optional<Vec2> Engine::quantity(const Item& item, const TowerValues& t) const {
  const AlarmSpec& s = *item.spec;
  const bool vs_ref = s.against == Against::reference;
  if (vs_ref && !reference_) return std::nullopt;
  auto find = [&](const TowerValues& tv, const std::string& name) -> const LevelValues* {
    for (const auto& l : tv.levels) {
      if (l.name == name) return &l;
    }
    return nullptr;
  };
  switch (s.kind) {
    case Kind::tilt:
    case Kind::rate: {
      const LevelValues* now = find(t, s.level);
      if (!now) return std::nullopt;
      Vec2 v{now->xt_deg, now->yt_deg};
      if (vs_ref && s.kind == Kind::tilt) {
        const LevelValues* ref = find(*reference_, s.level);
        if (!ref) return std::nullopt;
        v = {now->xt_deg - ref->xt_deg, now->yt_deg - ref->yt_deg};
      }
      return v;
    }
    case Kind::displacement: {
      Vec2 v{t.top_dx_t_m, t.top_dy_t_m};
      if (vs_ref) v = {v[0] - reference_->top_dx_t_m, v[1] - reference_->top_dy_t_m};
      return v;
    }
    case Kind::plumbness: {
      auto offset = [&](const TowerValues& tv) -> std::optional<Vec2> {
        const LevelValues* hi = find(tv, s.level);
        if (!hi) return std::nullopt;
        Vec2 lo_d{0.0, 0.0};
        double lo_h = 0.0;  // the base: no displacement at height 0 (conventions.md §5)
        if (!s.from_level.empty()) {
          const LevelValues* lo = find(tv, s.from_level);
          if (!lo) return std::nullopt;
          lo_d = {lo->dx_t_m, lo->dy_t_m};
          lo_h = lo->height_m;
        }
        const double dh = hi->height_m - lo_h;
        if (!(dh > 0.0)) return std::nullopt;
        return Vec2{(hi->dx_t_m - lo_d[0]) / dh, (hi->dy_t_m - lo_d[1]) / dh};
      };
      auto now = offset(t);
      if (!now) return std::nullopt;
      if (!vs_ref) return now;
      auto ref = offset(*reference_);
      if (!ref) return std::nullopt;
      return Vec2{(*now)[0] - (*ref)[0], (*now)[1] - (*ref)[1]};
    }
    case Kind::disagreement:
    case Kind::silent:
      return std::nullopt;
  }
  return std::nullopt;
}

void Engine::on_tower(MonoTime t, const TowerValues& tower) {
  for (auto& i : items_) {
    if (!is_structural(i->spec->kind)) continue;
    auto q = quantity(*i, tower);
    if (!q) continue;
    i->mean.add(t, *q);
    if (i->spec->kind == Kind::rate) {
      if (auto m = i->mean.mean(t)) i->rate.add(t, *m);
    }
  }
}

std::vector<AlarmEvent> Engine::evaluate(MonoTime now, std::int64_t utc_ns, Nanos max_sample_age) {
  std::vector<AlarmEvent> out;
  auto record = [&](Item& i, std::optional<Change> c) {
    if (c) out.push_back({i.spec, *c});
  };
  // 1. Disagreements first: they decide which levels' values are suspect.
  std::set<std::string> suspect_levels;
  for (auto& i : items_) {
    if (i->spec->kind != Kind::disagreement) continue;
    const auto a = sensors_.find(i->spec->sensors.at(0));
    const auto b = sensors_.find(i->spec->sensors.at(1));
    std::optional<double> value;
    if (a != sensors_.end() && b != sensors_.end() && a->second.xt_yt && b->second.xt_yt &&
        now - a->second.xt_yt_at <= max_sample_age && now - b->second.xt_yt_at <= max_sample_age) {
      const MonoTime newest = std::max(a->second.xt_yt_at, b->second.xt_yt_at);
      if (!i->fed || newest > *i->fed) {
        const Vec2& va = *a->second.xt_yt;
        const Vec2& vb = *b->second.xt_yt;
        i->mean.add(newest, {va[0] - vb[0], va[1] - vb[1]});
        i->fed = newest;
      }
      if (auto m = i->mean.mean(now)) value = std::hypot((*m)[0], (*m)[1]);
    }
    record(*i, i->eval.update(now, utc_ns, value, false));
    if (i->eval.engaged()) suspect_levels.insert(i->spec->level);
  }
  // 2. Structural alarms, held while a level they depend on is suspect.
  for (auto& i : items_) {
    const Kind k = i->spec->kind;
    if (!is_structural(k)) continue;
    std::optional<double> value;
    if (k == Kind::rate) {
      value = i->rate.per_hour(now);
    } else if (auto m = i->mean.mean(now)) {
      if (k == Kind::tilt)
        value = tilt_magnitude_deg(*m);
      else if (k == Kind::displacement)
        value = 1000.0 * std::hypot((*m)[0], (*m)[1]);
      else
        value = std::hypot((*m)[0], (*m)[1]);
    }
    i->suspect = false;
    for (const auto& l : levels_of(*i)) i->suspect = i->suspect || suspect_levels.count(l) > 0;
    record(*i, i->eval.update(now, utc_ns, value, i->suspect));
  }
  // 3. Silent sensors.
  for (auto& i : items_) {
    if (i->spec->kind != Kind::silent) continue;
    const auto s = sensors_.find(i->spec->sensors.at(0));
    std::optional<double> value;
    if (s != sensors_.end()) value = std::chrono::duration<double>(now - s->second.last).count();
    record(*i, i->eval.update(now, utc_ns, value, false));
  }
  return out;
}

Result<AlarmEvent> Engine::acknowledge(const std::string& id, std::int64_t utc_ns,
                                       const std::string& who, const std::string& reason) {
  for (auto& i : items_) {
    if (i->spec->id != id) continue;
    auto c = i->eval.acknowledge(utc_ns, who, reason);
    if (!c) return unexpected(std::move(c).error());
    return AlarmEvent{i->spec, *c};
  }
  return fail(Errc::not_found, "no alarm '" + id + "' in the configuration");
}

std::vector<AlarmView> Engine::list() const {
  std::vector<AlarmView> out;
  for (const auto& i : items_) {
    out.push_back({i->spec, i->eval.status(), i->eval.current_limit(), i->suspect});
  }
  return out;
}

Counts Engine::counts() const {
  Counts c;
  for (const auto& i : items_) {
    ++c.configured;
    switch (i->eval.status().state()) {
      case State::ok:
        break;
      case State::warn:
        ++c.warn;
        ++c.active;
        break;
      case State::alarm:
        ++c.alarm;
        ++c.active;
        break;
      case State::acknowledged:
        ++c.acknowledged;
        ++c.active;
        break;
    }
  }
  return c;
}

std::optional<MonoTime> Engine::next_deadline(MonoTime now) const {
  std::optional<MonoTime> d;
  auto consider = [&](MonoTime t) {
    if (t > now && (!d || t < *d)) d = t;
  };
  for (const auto& i : items_) {
    if (auto t = i->eval.deadline()) consider(*t);
    if (i->spec->kind != Kind::silent) continue;
    // The next limit the age will pass, from the sensor's latest sample.
    const auto s = sensors_.find(i->spec->sensors.at(0));
    if (s == sensors_.end()) continue;
    for (auto lim : {i->eval.limits().warn, i->eval.limits().alarm}) {
      if (!lim) continue;
      consider(s->second.last + ns_of(*lim));
    }
  }
  return d;
}

}  // namespace plumb::alarms
