// SPDX-License-Identifier: Apache-2.0
// The state machine and the smoothing of plumb::alarms in virtual time (docs/alarms.md
// "State machine", "Smoothing"): explicit timestamps, nothing sleeps.
#include "plumb/alarms/evaluator.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "plumb/alarms/smoothing.hpp"

namespace {

using namespace plumb::alarms;
constexpr std::int64_t kS = 1'000'000'000;
constexpr std::int64_t kUtc0 = 1'800'000'000 * kS;
// A monotonic time `ns` nanoseconds after the clock's zero (the tests count from there).
constexpr plumb::MonoTime at(std::int64_t ns) { return plumb::mono_time(ns); }

Limits limits(double warn, double alarm, double hysteresis, double persistence_s) {
  Limits l;
  if (warn > 0) l.warn = warn;
  if (alarm > 0) l.alarm = alarm;
  l.hysteresis = hysteresis;
  l.persistence = plumb::Nanos(static_cast<std::int64_t>(persistence_s * kS));
  return l;
}

TEST(AlarmEvaluator, RaisesOnlyAfterPersistence) {
  Evaluator e(limits(0, 1.0, 0.8, 5));
  for (int t = 0; t < 5; ++t) EXPECT_FALSE(e.update(at(t * kS), kUtc0 + t * kS, 1.2, false)) << t;
  EXPECT_EQ(e.deadline(), at(5 * kS));
  auto c = e.update(at(5 * kS), kUtc0 + 5 * kS, 1.2, false);
  ASSERT_TRUE(c);
  EXPECT_EQ(c->kind, ChangeKind::raised);
  EXPECT_EQ(c->previous, State::ok);
  EXPECT_EQ(c->state, State::alarm);
  EXPECT_DOUBLE_EQ(c->limit, 1.0);
  EXPECT_DOUBLE_EQ(c->value, 1.2);
  EXPECT_EQ(e.status().since_utc_ns, kUtc0 + 5 * kS);
  // Not raised again while it stays.
  for (int t = 6; t < 20; ++t) EXPECT_FALSE(e.update(at(t * kS), kUtc0 + t * kS, 1.3, false));
}

TEST(AlarmEvaluator, ABreakRestartsPersistence) {
  Evaluator e(limits(0, 1.0, 0.8, 5));
  for (int t = 0; t < 4; ++t) EXPECT_FALSE(e.update(at(t * kS), 0, 1.2, false));
  EXPECT_FALSE(e.update(at(4 * kS), 0, 0.99, false));  // one value below: the onset is gone
  for (int t = 5; t < 10; ++t) EXPECT_FALSE(e.update(at(t * kS), 0, 1.2, false)) << t;
  EXPECT_TRUE(e.update(at(10 * kS), 0, 1.2, false));
  // A held evaluation (no value, or suspect) also breaks it.
  Evaluator h(limits(0, 1.0, 0.8, 2));
  EXPECT_FALSE(h.update(at(0), 0, 1.2, false));
  EXPECT_FALSE(h.update(at(1 * kS), 0, 1.2, true));
  EXPECT_FALSE(h.update(at(2 * kS), 0, std::nullopt, false));
  EXPECT_FALSE(h.update(at(3 * kS), 0, 1.2, false));
  EXPECT_FALSE(h.update(at(4 * kS), 0, 1.2, false));
  EXPECT_TRUE(h.update(at(5 * kS), 0, 1.2, false));
}

TEST(AlarmEvaluator, ClearsBelowHysteresisOnly) {
  Evaluator e(limits(0, 1.0, 0.8, 0));
  ASSERT_TRUE(e.update(at(0), 0, 1.1, false));
  EXPECT_FALSE(e.update(at(1 * kS), 0, 0.95, false));  // below the limit, above 0.8: stays
  EXPECT_FALSE(e.update(at(2 * kS), 0, 0.81, false));
  auto c = e.update(at(3 * kS), 0, 0.79, false);
  ASSERT_TRUE(c);
  EXPECT_EQ(c->kind, ChangeKind::cleared);
  EXPECT_EQ(c->previous, State::alarm);
  EXPECT_EQ(c->state, State::ok);
  EXPECT_DOUBLE_EQ(c->limit, 1.0);
}

TEST(AlarmEvaluator, WarnThenAlarmThenDownToWarn) {
  Evaluator e(limits(0.5, 1.0, 0.9, 0));
  auto w = e.update(at(0), 0, 0.6, false);
  ASSERT_TRUE(w);
  EXPECT_EQ(w->state, State::warn);
  auto a = e.update(at(1 * kS), 0, 1.05, false);
  ASSERT_TRUE(a);
  EXPECT_EQ(a->previous, State::warn);
  EXPECT_EQ(a->state, State::alarm);
  auto d = e.update(at(2 * kS), 0, 0.7, false);  // below 0.9, above 0.45: warn
  ASSERT_TRUE(d);
  EXPECT_EQ(d->kind, ChangeKind::cleared);
  EXPECT_EQ(d->state, State::warn);
  auto ok = e.update(at(3 * kS), 0, 0.44, false);
  ASSERT_TRUE(ok);
  EXPECT_EQ(ok->state, State::ok);
  // Straight past warn to alarm with persistence: the alarm's own onset counts.
  Evaluator p(limits(0.5, 1.0, 0.9, 3));
  EXPECT_FALSE(p.update(at(0), 0, 0.6, false));
  EXPECT_FALSE(p.update(at(1 * kS), 0, 1.2, false));
  auto pw = p.update(at(3 * kS), 0, 1.2, false);  // warn's onset at 0 s: 3 s held
  ASSERT_TRUE(pw);
  EXPECT_EQ(pw->state, State::warn);
  auto pa = p.update(at(4 * kS), 0, 1.2, false);  // alarm's onset at 1 s
  ASSERT_TRUE(pa);
  EXPECT_EQ(pa->state, State::alarm);
}

TEST(AlarmEvaluator, ClearingNeedsPersistenceToo) {
  Evaluator e(limits(0, 1.0, 0.8, 4));
  for (int t = 0; t <= 4; ++t) (void)e.update(at(t * kS), 0, 1.5, false);
  ASSERT_EQ(e.status().severity, Severity::alarm);
  for (int t = 5; t < 9; ++t) EXPECT_FALSE(e.update(at(t * kS), 0, 0.5, false)) << t;
  EXPECT_TRUE(e.update(at(9 * kS), 0, 0.5, false));
}

TEST(AlarmEvaluator, AcknowledgeAndEscalation) {
  Evaluator e(limits(0.5, 1.0, 0.9, 0));
  EXPECT_FALSE(e.acknowledge(0, "root", "x"));  // nothing active
  ASSERT_TRUE(e.update(at(0), 0, 0.6, false));
  auto ack = e.acknowledge(kUtc0, "uid 0 (root)", "crew on site");
  ASSERT_TRUE(ack);
  EXPECT_EQ(ack->kind, ChangeKind::acknowledged);
  EXPECT_EQ(ack->previous, State::warn);
  EXPECT_EQ(ack->state, State::acknowledged);
  EXPECT_EQ(e.status().reason, "crew on site");
  EXPECT_FALSE(e.acknowledge(kUtc0, "root", "again"));  // already acknowledged
  // A higher severity is not covered by the acknowledgement of a lower one.
  auto up = e.update(at(1 * kS), 0, 1.2, false);
  ASSERT_TRUE(up);
  EXPECT_EQ(up->previous, State::acknowledged);
  EXPECT_EQ(up->state, State::alarm);
  ASSERT_TRUE(e.acknowledge(kUtc0, "root", "seen"));
  auto down = e.update(at(2 * kS), 0, 0.6, false);  // alarm -> warn: still acknowledged
  ASSERT_TRUE(down);
  EXPECT_EQ(down->state, State::acknowledged);
  auto clear = e.update(at(3 * kS), 0, 0.1, false);
  ASSERT_TRUE(clear);
  EXPECT_EQ(clear->state, State::ok);
  EXPECT_FALSE(e.status().acknowledged);
}

TEST(AlarmEvaluator, RestoredStateIsNotRaisedAgain) {
  Evaluator first(limits(0, 1.0, 0.8, 2));
  for (int t = 0; t <= 2; ++t) (void)first.update(at(t * kS), 0, 1.2, false);
  ASSERT_EQ(first.status().state(), State::alarm);
  Evaluator again(limits(0, 1.0, 0.8, 2));  // a restart
  again.restore(first.status());
  for (int t = 0; t < 30; ++t) EXPECT_FALSE(again.update(at(t * kS), 0, 1.2, false)) << t;
  EXPECT_EQ(again.status().state(), State::alarm);
}

TEST(AlarmSmoothing, MeanOverWindowWithWarmUp) {
  WindowMean m(plumb::Nanos(10 * kS));
  m.add(at(0), {1.0, 2.0});
  EXPECT_FALSE(m.mean(at(0)));  // spans 0 s of 10
  for (int t = 1; t <= 4; ++t) m.add(at(t * kS), {1.0, 2.0});
  EXPECT_FALSE(m.mean(at(4 * kS)));  // 4 s < half the window
  m.add(at(5 * kS), {3.0, 2.0});
  auto v = m.mean(at(5 * kS));
  ASSERT_TRUE(v);
  EXPECT_NEAR((*v)[0], (5 * 1.0 + 3.0) / 6, 1e-12);
  EXPECT_FALSE(m.mean(at(30 * kS)));  // everything older than the window
  WindowMean latest(plumb::Nanos(0));
  latest.add(at(0), {1, 1});
  latest.add(at(1), {2, 3});
  EXPECT_EQ(latest.mean(at(1)), (Vec2{2, 3}));
}

TEST(AlarmSmoothing, SwayAveragesOut) {
  // A lean of 0.08 deg along x_T with a sway of 0.05 deg, period 6.5 s, sampled at 5 Hz: the
  // 60 s mean stays within a few thousandths of the lean.
  WindowMean m(plumb::Nanos(60 * kS));
  double worst = 0;
  for (int i = 0; i < 5 * 300; ++i) {
    const std::int64_t t = i * kS / 5;
    const double sway = 0.05 * std::sin(2 * std::numbers::pi * static_cast<double>(t) / (6.5 * kS));
    m.add(at(t), {0.08 + sway, 0.0});
    if (auto v = m.mean(at(t))) worst = std::max(worst, std::abs((*v)[0] - 0.08));
  }
  EXPECT_LT(worst, 0.004);
}

TEST(AlarmSmoothing, RatePerHour) {
  RateOverWindow r(plumb::Nanos(600 * kS));
  for (int t = 0; t <= 600; t += 10) r.add(at(t * kS), {0.001 * t / 60.0, 0.0});  // 0.06 deg/h
  auto v = r.per_hour(at(600 * kS));
  ASSERT_TRUE(v);
  EXPECT_NEAR(*v, 0.06, 1e-9);
  RateOverWindow young(plumb::Nanos(600 * kS));
  young.add(at(0), {0, 0});
  young.add(at(200 * kS), {1, 0});
  EXPECT_FALSE(young.per_hour(at(200 * kS)));  // spans a third of the window
}

}  // namespace
