// SPDX-License-Identifier: Apache-2.0
// Every configured alarm of one tower: the quantity of each kind from the corrected tower
// values, smoothed, against the reference epoch where asked, through each alarm's state
// machine (docs/alarms.md). Pure: the caller feeds values and times, and stores and
// announces the changes it gets back.
//
// Quantities (docs/alarms.md "Kinds"; frames and signs docs/conventions.md §5), each a
// 2-vector smoothed per component, then its magnitude:
//   tilt          (X_T, Y_T) of the level -> tau = acos(sqrt(1 - sin^2 X - sin^2 Y)), deg
//   rate          the smoothed (X_T, Y_T) -> |change| / hours over rate_window_s, deg/h
//   displacement  the top's (dx_T, dy_T) -> 1000 * hypot, mm
//   plumbness     (d(upper) - d(lower)) / (h_upper - h_lower) -> hypot, m/m (base: d = 0, h = 0)
//   disagreement  (X_T,a - X_T,b, Y_T,a - Y_T,b) of two sensors of a level -> hypot, deg
//   silent        the age of a sensor's latest sample, s (not smoothed)
// With against = reference the tower quantities are now - reference (the reference's values
// integrated with the current configuration, as `tower --since reference` reports them).
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "plumb/alarms/evaluator.hpp"
#include "plumb/alarms/smoothing.hpp"
#include "plumb/alarms/spec.hpp"
#include "plumb/result.hpp"

namespace plumb::alarms {

// A level's corrected values at one instant (the daemon's tower snapshot).
struct LevelValues {
  std::string name;
  double height_m = 0.0;
  double xt_deg = 0.0;  // axis tilts X_T, Y_T (+ end up, conventions.md §5)
  double yt_deg = 0.0;
  double dx_t_m = 0.0;  // displacement of the tower axis at this height (tower frame)
  double dy_t_m = 0.0;
};

struct TowerValues {
  std::vector<LevelValues> levels;  // every configured level, bottom up
  double top_dx_t_m = 0.0;
  double top_dy_t_m = 0.0;
};

// An alarm as a client sees it (the `alarms` method).
struct AlarmView {
  const AlarmSpec* spec = nullptr;
  AlarmStatus status;
  double limit = 0.0;    // the limit that matters now (Evaluator::current_limit)
  bool suspect = false;  // held: a disagreement on a level it depends on
};

// A change with what it is about, for the event and the hook.
struct AlarmEvent {
  const AlarmSpec* spec = nullptr;
  Change change;
};

struct Counts {
  int configured = 0, active = 0, warn = 0, alarm = 0, acknowledged = 0;
};

class Engine {
 public:
  // specs: validated (config/src/alarm_config.cpp). level_order: the level names bottom up.
  Engine(std::vector<AlarmSpec> specs, std::vector<std::string> level_order);
  ~Engine();
  Engine(const Engine&) = delete;
  Engine& operator=(const Engine&) = delete;

  // State of an alarm stored earlier (a restart): no event, the state goes on from there.
  void restore(const std::string& id, const AlarmStatus& status);
  // The tower's reference epoch, integrated with the current configuration; nullopt: none.
  void set_reference(std::optional<TowerValues> reference);
  [[nodiscard]] bool has_reference() const noexcept { return reference_.has_value(); }

  // A corrected sample of a sensor (axis tilts in the tower frame), or a sample without
  // corrected values (values nullopt): both count as "a sample" for silent.
  void on_sample(const std::string& sensor, MonoTime t, std::optional<Vec2> xt_yt_deg);
  // A sensor is configured from `t` on (start, reload): silent counts from there.
  void watch_sensor(const std::string& sensor, MonoTime t);
  // A new tower snapshot (t: its instant).
  void on_tower(MonoTime t, const TowerValues& tower);
  // Evaluates every alarm at `now` / utc_ns; max_sample_age is how old a sensor's latest
  // sample may be to be compared with another's (disagreement).
  std::vector<AlarmEvent> evaluate(MonoTime now, std::int64_t utc_ns, Nanos max_sample_age);
  Result<AlarmEvent> acknowledge(const std::string& id, std::int64_t utc_ns, const std::string& who,
                                 const std::string& reason);

  [[nodiscard]] std::vector<AlarmView> list() const;
  [[nodiscard]] Counts counts() const;
  // When evaluate() should run again without new values (a persistence completing, a
  // sensor going silent), strictly after `now`; nullopt: only when values arrive.
  [[nodiscard]] std::optional<MonoTime> next_deadline(MonoTime now) const;
  [[nodiscard]] const std::vector<AlarmSpec>& specs() const noexcept { return specs_; }

 private:
  struct Item;
  struct SensorSeen {
    MonoTime last{};            // latest sample (or watch start)
    std::optional<Vec2> xt_yt;  // latest corrected values
    MonoTime xt_yt_at{};
  };
  [[nodiscard]] std::optional<Vec2> quantity(const Item& item, const TowerValues& t) const;
  [[nodiscard]] std::set<std::string> levels_of(const Item& item) const;
  [[nodiscard]] int level_index(const std::string& name) const;

  std::vector<AlarmSpec> specs_;
  std::vector<std::string> level_order_;
  std::vector<std::unique_ptr<Item>> items_;
  std::map<std::string, SensorSeen> sensors_;
  std::optional<TowerValues> reference_;
};

}  // namespace plumb::alarms
