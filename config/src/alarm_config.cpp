// SPDX-License-Identifier: Apache-2.0
// [[alarm]] and [alarms] of plumbd's configuration (alarm_config.hpp, docs/alarms.md
// "Configuration"). Every problem names the key and its line, as the rest of config/ does.
#include "alarm_config.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <map>
#include <set>

namespace plumb::config::detail {
namespace {

using alarms::AlarmSpec;
using alarms::Kind;

int line_of(const toml::node& n) { return static_cast<int>(n.source().begin.line); }

// The keys of one table, each read at most once; the rest are reported as unknown.
class Keys {
 public:
  Keys(const toml::table& t, std::string prefix, std::vector<AlarmProblem>& p)
      : t_(t), prefix_(std::move(prefix)), p_(p) {}
  std::string path(std::string_view k) const { return fmt::format("{}.{}", prefix_, k); }
  void add(const toml::node* n, std::string_view k, std::string what) {
    p_.push_back({n != nullptr ? line_of(*n) : line_of(t_), path(k), std::move(what)});
  }
  const toml::node* get(std::string_view k) {
    used_.insert(std::string(k));
    return t_.get(k);
  }
  bool has(std::string_view k) const { return t_.contains(k); }
  bool string(std::string_view k, std::string& out, bool required = false) {
    const toml::node* n = get(k);
    if (n == nullptr) {
      if (required) add(nullptr, k, "missing; expected a string");
      return false;
    }
    if (const auto* s = n->as_string()) {
      out = s->get();
      return true;
    }
    add(n, k, "expected a string");
    return false;
  }
  bool number(std::string_view k, double& out, double lo, double hi) {
    const toml::node* n = get(k);
    if (n == nullptr) return false;
    double v = 0;
    if (const auto* f = n->as_floating_point()) {
      v = f->get();
    } else if (const auto* i = n->as_integer()) {
      v = static_cast<double>(i->get());
    } else {
      add(n, k, fmt::format("expected a number in [{}, {}]", lo, hi));
      return false;
    }
    if (!(v >= lo && v <= hi)) {
      add(n, k, fmt::format("expected a number in [{}, {}], got {}", lo, hi, v));
      return false;
    }
    out = v;
    return true;
  }
  // A key that does not apply to this alarm's kind.
  void not_for(std::string_view k, std::string_view kinds) {
    if (const toml::node* n = get(k)) add(n, k, fmt::format("applies to kind {} only", kinds));
  }
  void finish() {
    for (auto&& [k, v] : t_) {
      if (used_.count(std::string(k.str())) == 0) {
        p_.push_back({static_cast<int>(k.source().begin.line), path(k.str()), "unknown key"});
      }
    }
  }
  [[nodiscard]] int line() const { return line_of(t_); }

 private:
  const toml::table& t_;
  std::string prefix_;
  std::vector<AlarmProblem>& p_;
  std::set<std::string> used_;
};

// An id is also an MQTT topic level (alarm/<id>) and an environment value: a plain word.
bool valid_id(const std::string& id) {
  return !id.empty() && id.size() <= 64 && std::all_of(id.begin(), id.end(), [](char ch) {
    return (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9') ||
           ch == '-' || ch == '_' || ch == '.';
  });
}

std::string kind_names() {
  std::string s;
  for (Kind k : {Kind::plumbness, Kind::tilt, Kind::displacement, Kind::rate, Kind::disagreement,
                 Kind::silent}) {
    s += (s.empty() ? "" : ", ") + std::string(alarms::to_string(k));
  }
  return s;
}

std::string preset_names() {
  std::string s;
  for (const auto& p : alarms::plumbness_presets())
    s += (s.empty() ? "" : ", ") + std::string(p.name);
  return s;
}

const Level* level_named(const Config& c, const std::string& name) {
  for (const auto& l : c.levels) {
    if (l.name == name) return &l;
  }
  return nullptr;
}

const Sensor* sensor_named(const Config& c, const std::string& id) {
  for (const auto& s : c.sensors) {
    if (s.id == id) return &s;
  }
  return nullptr;
}

void read_level_keys(Keys& r, const Config& c, AlarmSpec& a) {
  const bool wants_level = a.kind != Kind::displacement && a.kind != Kind::silent;
  if (!wants_level) {
    r.not_for("level", "plumbness, tilt, rate, disagreement");
  } else if (r.string("level", a.level, true) && !level_named(c, a.level)) {
    r.add(r.get("level"), "level", fmt::format("no [[level]] named '{}'", a.level));
  }
  if (a.kind != Kind::plumbness) {
    r.not_for("from_level", "plumbness");
    return;
  }
  std::string from;
  if (r.string("from_level", from) && from != "base") {
    const Level* lo = level_named(c, from);
    const Level* hi = level_named(c, a.level);
    if (!lo) {
      r.add(r.get("from_level"), "from_level",
            fmt::format("no [[level]] named '{}' (\"base\" for the tower base)", from));
    } else if (hi && !(lo->height_m < hi->height_m)) {
      r.add(r.get("from_level"), "from_level",
            fmt::format("level '{}' ({} m) is not below level '{}' ({} m)", from, lo->height_m,
                        a.level, hi->height_m));
    } else {
      a.from_level = from;
    }
  }
}

void read_sensor_keys(Keys& r, const Config& c, AlarmSpec& a) {
  if (a.kind == Kind::silent) {
    r.not_for("sensors", "disagreement");
    std::string id;
    if (r.string("sensor", id, true)) {
      if (!sensor_named(c, id)) {
        r.add(r.get("sensor"), "sensor", fmt::format("no [[sensor]] with id '{}'", id));
      } else {
        a.sensors = {id};
      }
    }
    return;
  }
  r.not_for("sensor", "silent");
  if (a.kind != Kind::disagreement) {
    r.not_for("sensors", "disagreement");
    return;
  }
  std::vector<std::string> ids;
  if (const toml::node* n = r.get("sensors")) {
    const auto* arr = n->as_array();
    if (arr == nullptr || arr->size() != 2 || !arr->is_homogeneous(toml::node_type::string)) {
      r.add(n, "sensors", "expected two sensor ids, e.g. [\"L3-a\", \"L3-b\"]");
      return;
    }
    for (const auto& el : *arr) ids.push_back(el.as_string()->get());
  } else {
    for (const auto& s : c.sensors) {
      if (s.level == a.level) ids.push_back(s.id);
    }
    if (ids.size() != 2) {
      r.add(nullptr, "sensors",
            fmt::format("missing; level '{}' has {} sensors, so name the two to compare", a.level,
                        ids.size()));
      return;
    }
  }
  for (const auto& id : ids) {
    const Sensor* s = sensor_named(c, id);
    if (!s) {
      r.add(r.get("sensors"), "sensors", fmt::format("no [[sensor]] with id '{}'", id));
      return;
    }
    if (s->level != a.level) {
      r.add(r.get("sensors"), "sensors",
            fmt::format("sensor '{}' is at level '{}', not '{}'", id, s->level, a.level));
      return;
    }
  }
  if (ids[0] == ids[1]) {
    r.add(r.get("sensors"), "sensors", "expected two different sensors");
    return;
  }
  a.sensors = ids;
}

void read_limits(Keys& r, AlarmSpec& a) {
  constexpr double kMax = 1e9;
  double v = 0;
  if (r.number("warn_limit", v, 0.0, kMax)) a.warn_limit = v;
  if (r.number("alarm_limit", v, 0.0, kMax)) a.alarm_limit = v;
  if (a.kind == Kind::plumbness) {
    std::string preset;
    if (r.string("preset", preset)) {
      const alarms::Preset* p = alarms::find_preset(preset);
      if (!p) {
        r.add(r.get("preset"), "preset",
              fmt::format("expected one of {}, got '{}'", preset_names(), preset));
      } else if (r.has("alarm_limit")) {
        r.add(r.get("preset"), "preset", "give either preset or alarm_limit, not both");
      } else {
        a.preset = preset;
        a.alarm_limit = p->limit;
      }
    }
  } else {
    r.not_for("preset", "plumbness");
  }
  for (const char* k : {"warn_limit", "alarm_limit"}) {
    const auto& lim = std::string_view(k) == "warn_limit" ? a.warn_limit : a.alarm_limit;
    if (lim && !(*lim > 0.0)) r.add(r.get(k), k, "expected a limit greater than 0");
  }
  if (!a.warn_limit && !a.alarm_limit) {
    r.add(nullptr, "alarm_limit",
          a.kind == Kind::plumbness ? "missing; expected warn_limit, alarm_limit or preset"
                                    : "missing; expected warn_limit or alarm_limit (or both)");
  }
  if (a.warn_limit && a.alarm_limit && !(*a.warn_limit < *a.alarm_limit)) {
    r.add(r.get("warn_limit"), "warn_limit",
          fmt::format("{} is not below alarm_limit {}", *a.warn_limit, *a.alarm_limit));
  }
  r.number("hysteresis", a.hysteresis, 0.01, 1.0);
}

void read_one(Keys& r, const Config& c, AlarmSpec& a) {
  a.line = r.line();
  if (r.string("id", a.id, true) && !valid_id(a.id)) {
    r.add(r.get("id"), "id",
          fmt::format("'{}': expected 1-64 characters of A-Z a-z 0-9 - _ .", a.id));
  }
  std::string kind;
  if (!r.string("kind", kind, true)) return;
  const auto k = alarms::kind_from_string(kind);
  if (!k) {
    r.add(r.get("kind"), "kind", fmt::format("expected one of {}, got '{}'", kind_names(), kind));
    return;
  }
  a.kind = *k;
  a.persistence_s = a.kind == Kind::silent ? 0.0 : 60.0;
  read_level_keys(r, c, a);
  read_sensor_keys(r, c, a);
  read_limits(r, a);
  r.number("persistence_s", a.persistence_s, 0.0, 86'400.0);
  if (a.kind == Kind::silent) {
    r.not_for("window_s", "plumbness, tilt, displacement, rate, disagreement");
  } else {
    r.number("window_s", a.window_s, 0.0, 86'400.0);
  }
  if (a.kind == Kind::rate) {
    r.number("rate_window_s", a.rate_window_s, 60.0, 30.0 * 86'400.0);
  } else {
    r.not_for("rate_window_s", "rate");
  }
  if (alarms::is_structural(a.kind)) {
    std::string against;
    if (r.string("against", against)) {
      if (against == "reference") {
        a.against = alarms::Against::reference;
      } else if (against != "absolute") {
        r.add(r.get("against"), "against",
              fmt::format("expected one of absolute, reference, got '{}'", against));
      }
    }
    if (a.kind == Kind::rate && a.against == alarms::Against::reference) {
      r.add(r.get("against"), "against", "a rate is a change already: expected absolute");
    }
  } else {
    r.not_for("against", "plumbness, tilt, displacement, rate");
  }
}

void read_hook(const toml::table& t, alarms::HookSettings& h, std::vector<AlarmProblem>& problems) {
  Keys r(t, "alarms", problems);
  if (r.string("on_alarm", h.command) && !h.command.empty() && h.command.front() != '/') {
    r.add(r.get("on_alarm"), "on_alarm",
          fmt::format("'{}': expected an absolute path of a program (it is run without a shell)",
                      h.command));
  }
  r.number("on_alarm_timeout_s", h.timeout_s, 0.1, 3600.0);
  double q = static_cast<double>(h.queue);
  if (r.number("on_alarm_queue", q, 1.0, 1024.0)) {
    if (q != static_cast<double>(static_cast<std::int64_t>(q))) {
      r.add(r.get("on_alarm_queue"), "on_alarm_queue", "expected an integer in [1, 1024]");
    }
    h.queue = static_cast<std::int64_t>(q);
  }
  r.finish();
}

}  // namespace

void read_alarm_config(const toml::table& root, Config& c, std::vector<AlarmProblem>& problems) {
  if (const toml::node* n = root.get("alarms")) {
    if (const auto* t = n->as_table()) {
      read_hook(*t, c.alarm_hook, problems);
    } else {
      problems.push_back({line_of(*n), "alarms", "expected a table ([alarms])"});
    }
  }
  const toml::node* n = root.get("alarm");
  if (n == nullptr) return;
  const auto* arr = n->as_array();
  if (arr == nullptr) {
    problems.push_back({line_of(*n), "alarm", "expected an array of tables ([[alarm]])"});
    return;
  }
  std::map<std::string, int> seen;
  std::size_t idx = 0;
  for (const toml::node& el : *arr) {
    const std::string key = fmt::format("alarm[{}]", idx++);
    const auto* t = el.as_table();
    if (t == nullptr) {
      problems.push_back({line_of(el), key, "expected a table"});
      continue;
    }
    Keys r(*t, key, problems);
    AlarmSpec a;
    a.key = key;
    read_one(r, c, a);
    r.finish();
    if (!a.id.empty()) {
      if (auto [it, fresh] = seen.emplace(a.id, a.line); !fresh) {
        problems.push_back(
            {a.line, key + ".id",
             fmt::format("duplicate alarm id '{}' (first at line {})", a.id, it->second)});
      }
    }
    c.alarms.push_back(std::move(a));
  }
}

}  // namespace plumb::config::detail
