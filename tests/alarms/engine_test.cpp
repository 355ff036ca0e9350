// SPDX-License-Identifier: Apache-2.0
// plumb::alarms::Engine in virtual time: every kind's quantity (docs/alarms.md "Kinds"), the
// lean that raises after its persistence and the sway that does not, a faulty sensor that
// gives a disagreement and holds the structural alarms, silent sensors, the reference epoch.
#include "plumb/alarms/engine.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace {

using namespace plumb::alarms;
constexpr std::int64_t kS = 1'000'000'000;
constexpr std::int64_t kUtc0 = 1'800'000'000 * kS;
// A monotonic time `ns` nanoseconds after the clock's zero (the tests count from there).
constexpr plumb::MonoTime at(std::int64_t ns) { return plumb::mono_time(ns); }
constexpr plumb::Nanos kMaxAge(3 * kS);

AlarmSpec spec(const char* id, Kind kind, double alarm, double persistence_s = 0,
               double window_s = 0) {
  AlarmSpec s;
  s.id = id;
  s.kind = kind;
  s.alarm_limit = alarm;
  s.persistence_s = persistence_s;
  s.window_s = window_s;
  s.hysteresis = 0.8;
  s.level = "L2";
  return s;
}

// Two levels (10 m, 30 m); the displacement at each level is supplied directly.
TowerValues tower(double x1, double x2, double d1_m = 0, double d2_m = 0, double top_m = 0) {
  TowerValues t;
  t.levels = {{"L1", 10.0, x1, 0.0, d1_m, 0.0}, {"L2", 30.0, x2, 0.0, d2_m, 0.0}};
  t.top_dx_t_m = top_m;
  return t;
}

std::vector<AlarmEvent> step(Engine& e, std::int64_t t, const TowerValues& tv) {
  e.on_tower(at(t), tv);
  return e.evaluate(at(t), kUtc0 + t, kMaxAge);
}

TEST(AlarmEngine, SlowLeanRaisesAfterPersistenceAndSwayDoesNot) {
  // Tilt alarm 0.1 deg on L2, 13 s window (two sway periods), 20 s persistence. Sway of
  // 0.15 deg amplitude (peaks far beyond the limit) about 0.03 deg: never raised. Then a lean
  // of 0.002 deg/s.
  Engine e({spec("tilt-L2", Kind::tilt, 0.1, 20, 13)}, {"L1", "L2"});
  std::vector<AlarmEvent> all;
  const double w = 2 * std::numbers::pi / 6.5;
  std::int64_t raised_at = -1;
  for (int i = 0; i < 5 * 200; ++i) {
    const std::int64_t t = i * kS / 5;
    const double ts = static_cast<double>(t) / kS;
    const double lean = ts < 60 ? 0.03 : 0.03 + 0.002 * (ts - 60);
    for (auto& ev : step(e, t, tower(0, lean + 0.15 * std::sin(w * ts)))) {
      if (raised_at < 0) raised_at = t;
      all.push_back(ev);
    }
  }
  ASSERT_EQ(all.size(), 1u);
  EXPECT_EQ(all[0].change.state, State::alarm);
  // The smoothed lean (lagging 6.5 s behind) crosses 0.1 deg at 60 + 35 + 6.5 s; raised 20 s
  // later.
  const double at_s = static_cast<double>(raised_at) / kS;
  EXPECT_GT(at_s, 60 + 35 + 6.5 + 20 - 2);
  EXPECT_LT(at_s, 60 + 35 + 6.5 + 20 + 2);
}

TEST(AlarmEngine, FaultySensorGivesDisagreementAndHoldsStructural) {
  AlarmSpec d = spec("L2-sensors", Kind::disagreement, 0.05, 2, 2);
  d.sensors = {"a", "b"};
  Engine e({spec("tilt-L2", Kind::tilt, 0.1, 2, 2), d}, {"L1", "L2"});
  std::vector<AlarmEvent> all;
  for (int i = 0; i < 60; ++i) {
    const std::int64_t t = i * kS;
    // Sensor b reads 0.3 deg more than a (an offset fault); the level's mean is 0.15 deg.
    e.on_sample("a", at(t), Vec2{0.0, 0.0});
    e.on_sample("b", at(t), Vec2{0.3, 0.0});
    for (auto& ev : step(e, t, tower(0, 0.15))) all.push_back(ev);
  }
  ASSERT_EQ(all.size(), 1u);
  EXPECT_EQ(all[0].spec->id, "L2-sensors");
  EXPECT_EQ(all[0].change.state, State::alarm);
  EXPECT_NEAR(all[0].change.value, 0.3, 1e-9);
  const auto views = e.list();
  EXPECT_EQ(views[0].status.state(), State::ok);
  EXPECT_TRUE(views[0].suspect);
  EXPECT_EQ(e.counts().alarm, 1);
}

TEST(AlarmEngine, StaleSensorsAreNotCompared) {
  AlarmSpec d = spec("L2-sensors", Kind::disagreement, 0.05);
  d.sensors = {"a", "b"};
  Engine e({d}, {"L2"});
  e.on_sample("a", at(0), Vec2{0.0, 0.0});
  e.on_sample("b", at(0), Vec2{0.3, 0.0});
  EXPECT_TRUE(e.evaluate(at(10 * kS), kUtc0, kMaxAge).empty());  // both older than 3 s
}

TEST(AlarmEngine, PlumbnessBaseToLevelAndBetweenLevels) {
  AlarmSpec base = spec("plumb-base", Kind::plumbness, 0.0025);
  AlarmSpec between = spec("plumb-L1-L2", Kind::plumbness, 0.0025);
  between.from_level = "L1";
  Engine e({base, between}, {"L1", "L2"});
  // d(L1) = 0.02 m at 10 m, d(L2) = 0.08 m at 30 m: base-to-L2 0.08/30 = 0.00267 (over),
  // L1-to-L2 0.06/20 = 0.003 (over); then d(L2) = 0.065: 0.00217 and 0.00225 (under 0.0025,
  // over the hysteresis 0.8 * 0.0025 = 0.002); then 0.05: 0.00167 and 0.0015 (cleared).
  auto ev = step(e, 0, tower(0, 0, 0.02, 0.08));
  ASSERT_EQ(ev.size(), 2u);
  EXPECT_NEAR(ev[0].change.value, 0.08 / 30, 1e-12);
  EXPECT_NEAR(ev[1].change.value, 0.06 / 20, 1e-12);
  EXPECT_TRUE(step(e, kS, tower(0, 0, 0.02, 0.065)).empty());
  EXPECT_EQ(step(e, 2 * kS, tower(0, 0, 0.02, 0.05)).size(), 2u);  // 0.00167, 0.0015: cleared
}

TEST(AlarmEngine, DisplacementInMillimetresAndAgainstReference) {
  AlarmSpec total = spec("top", Kind::displacement, 50.0);
  AlarmSpec change = spec("top-change", Kind::displacement, 10.0);
  change.against = Against::reference;
  AlarmSpec tilt_change = spec("tilt-change", Kind::tilt, 0.01);
  tilt_change.against = Against::reference;
  Engine e({total, change, tilt_change}, {"L1", "L2"});
  // No reference: the reference-based alarms are not evaluated.
  auto ev = step(e, 0, tower(0, 0.05, 0, 0, 0.045));
  EXPECT_TRUE(ev.empty());
  EXPECT_FALSE(e.list()[1].status.value);
  e.set_reference(tower(0, 0.05, 0, 0, 0.030));
  ev = step(e, kS, tower(0, 0.065, 0, 0, 0.045));
  ASSERT_EQ(ev.size(), 2u);
  EXPECT_EQ(ev[0].spec->id, "top-change");
  EXPECT_NEAR(ev[0].change.value, 15.0, 1e-9);  // 45 mm - 30 mm
  EXPECT_EQ(ev[1].spec->id, "tilt-change");
  EXPECT_NEAR(ev[1].change.value, 0.015, 1e-9);
  EXPECT_NEAR(*e.list()[0].status.value, 45.0, 1e-9);
}

TEST(AlarmEngine, RateOfTilt) {
  AlarmSpec r = spec("rate-L2", Kind::rate, 0.5);
  r.rate_window_s = 600;
  Engine e({r}, {"L1", "L2"});
  std::vector<AlarmEvent> all;
  for (int t = 0; t <= 900; t += 5) {
    // 0.36 deg/h for 10 min, then 0.72 deg/h.
    const double x = t <= 600 ? 0.0001 * t : 0.06 + 0.0002 * (t - 600);
    for (auto& ev : step(e, t * kS, tower(0, x))) all.push_back(ev);
  }
  ASSERT_EQ(all.size(), 1u);
  EXPECT_GT(all[0].change.value, 0.5);
  EXPECT_LT(all[0].change.value, 0.72 + 1e-9);
}

TEST(AlarmEngine, SilentSensorAndDeadlines) {
  AlarmSpec s = spec("a-silent", Kind::silent, 30.0);
  s.warn_limit = 10.0;
  s.sensors = {"a"};
  Engine e({s}, {"L1"});
  e.watch_sensor("a", at(0));
  EXPECT_EQ(e.next_deadline(at(0)), at(10 * kS));
  e.on_sample("a", at(5 * kS), std::nullopt);  // a sample without corrected values still counts
  EXPECT_TRUE(e.evaluate(at(14 * kS), kUtc0, kMaxAge).empty());
  EXPECT_EQ(e.next_deadline(at(14 * kS)), at(15 * kS));
  auto w = e.evaluate(at(15 * kS), kUtc0, kMaxAge);
  ASSERT_EQ(w.size(), 1u);
  EXPECT_EQ(w[0].change.state, State::warn);
  EXPECT_EQ(e.next_deadline(at(15 * kS)), at(35 * kS));
  auto a = e.evaluate(at(35 * kS), kUtc0, kMaxAge);
  ASSERT_EQ(a.size(), 1u);
  EXPECT_EQ(a[0].change.state, State::alarm);
  EXPECT_FALSE(e.next_deadline(at(35 * kS)));  // nothing more to wait for
  e.on_sample("a", at(36 * kS), Vec2{0, 0});
  auto c = e.evaluate(at(36 * kS), kUtc0, kMaxAge);
  ASSERT_EQ(c.size(), 1u);
  EXPECT_EQ(c[0].change.state, State::ok);
}

TEST(AlarmEngine, AcknowledgeAndCounts) {
  Engine e({spec("tilt-L2", Kind::tilt, 0.1), spec("tilt-L2b", Kind::tilt, 1.0)}, {"L2"});
  EXPECT_EQ(step(e, 0, tower(0, 0.2)).size(), 1u);
  EXPECT_EQ(e.counts().alarm, 1);
  EXPECT_EQ(e.counts().configured, 2);
  EXPECT_FALSE(e.acknowledge("nope", kUtc0, "root", "x"));
  EXPECT_FALSE(e.acknowledge("tilt-L2b", kUtc0, "root", "x"));  // ok: nothing to acknowledge
  auto a = e.acknowledge("tilt-L2", kUtc0, "root", "inspected");
  ASSERT_TRUE(a);
  EXPECT_EQ(a->change.state, State::acknowledged);
  const auto c = e.counts();
  EXPECT_EQ(c.alarm, 0);
  EXPECT_EQ(c.acknowledged, 1);
  EXPECT_EQ(c.active, 1);
}

TEST(AlarmEngine, PresetsAreTheQuotedRatios) {
  ASSERT_NE(find_preset("tia-222-plumbness"), nullptr);
  EXPECT_DOUBLE_EQ(find_preset("tia-222-plumbness")->limit, 0.0025);
  EXPECT_DOUBLE_EQ(find_preset("eia-222-d-guyed")->limit, 1.0 / 400);
  EXPECT_DOUBLE_EQ(find_preset("eia-222-d-self-supporting")->limit, 1.0 / 250);
  EXPECT_DOUBLE_EQ(find_preset("eia-222-d-guyed-linearity")->limit, 1.0 / 1000);
  EXPECT_EQ(find_preset("tia"), nullptr);
  EXPECT_EQ(kind_from_string("plumbness"), Kind::plumbness);
  EXPECT_FALSE(kind_from_string("lean"));
  EXPECT_STREQ(unit_of(Kind::displacement), "mm");
  EXPECT_FALSE(is_structural(Kind::disagreement));
}

}  // namespace
