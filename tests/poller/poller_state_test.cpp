// SPDX-License-Identifier: Apache-2.0
// BusPoller states: ok -> degraded -> faulted, bounded exponential back-off, recovery, flags.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "fake_bus.hpp"
#include "plumb/poller/bus_poller.hpp"

namespace plumb::poller {
namespace {

using namespace std::chrono_literals;
using test::FakeBus;
using test::Mode;

// Every test here runs in virtual time (plumb/clock.hpp): the poller's thread and the fake
// bus wait on one VirtualClock, and clock.run_for() lets time jump to the next deadline
// whenever the poller sleeps. Bounds are therefore exact, with no allowance for scheduling
// noise, and a second of schedule takes microseconds.
constexpr std::size_t kPollerThread = 1;  // threads that wait on the clock: the poller's

std::unique_ptr<BusPoller> make(FakeBus*& raw, PollerOptions opt, std::vector<SensorPlan> plans,
                                const std::vector<std::string>& ids, Clock* clock = nullptr) {
  auto bus = std::make_unique<FakeBus>(clock);
  raw = bus.get();
  for (const auto& id : ids) raw->add(id);
  opt.clock = clock;
  auto r = BusPoller::create(std::move(bus), std::move(opt), std::move(plans));
  EXPECT_TRUE(r.has_value());
  return std::move(*r);
}

std::vector<PollerEvent> events_of(BusPoller& p, EventKind kind) {
  std::vector<PollerEvent> all, out;
  p.events().drain(all);
  for (auto& e : all)
    if (e.kind == kind) out.push_back(std::move(e));
  return out;
}

TEST(PollerState, FaultedSensorBacksOffExponentiallyBounded) {
  VirtualClock clock;
  PollerOptions opt;
  opt.transaction_deadline_ms = 10;
  opt.degraded_after = 1;
  opt.faulted_after = 3;
  opt.retries_per_cycle = 0;
  opt.backoff_initial_ms = 40;
  opt.backoff_max_ms = 160;
  FakeBus* bus = nullptr;
  SensorPlan p;
  p.interval_ms = 10;
  auto poller = make(bus, opt, {p}, {"bad"}, &clock);
  bus->at(0).mode = Mode::timeout;
  const std::int64_t t0 = to_mono_ns(clock.now());  // as the calls' and events' mono_ns
  poller->start();
  ASSERT_TRUE(clock.run_for(900ms, kPollerThread));
  test::stop_in_virtual_time(*poller, clock);
  const auto calls = bus->calls_of(0);
  // Attempts 1-3 at the interval (each a whole 10 ms deadline), then waits of 40, 80, 160,
  // 160 ms after each attempt's end: starts at 0, 10, 20, 70, 160, 330, 500, 670, 840 ms.
  const std::int64_t starts_ms[] = {0, 10, 20, 70, 160, 330, 500, 670, 840};
  ASSERT_EQ(calls.size(), std::size(starts_ms));
  for (std::size_t k = 0; k < calls.size(); ++k) {
    EXPECT_EQ(calls[k].start_ns - t0, starts_ms[k] * kNsPerMs) << "attempt " << k;
    EXPECT_EQ(calls[k].deadline_ns - calls[k].start_ns, 10 * kNsPerMs) << "attempt " << k;
    EXPECT_EQ(calls[k].end_ns, calls[k].deadline_ns) << "attempt " << k;
  }
  const auto st = poller->status();
  EXPECT_EQ(st[0].state, SensorState::faulted);
  EXPECT_EQ(st[0].backoff_ms, 160);
  EXPECT_EQ(st[0].consecutive_failures, 9);
  const auto changes = events_of(*poller, EventKind::state_change);
  ASSERT_EQ(changes.size(), 2u);
  EXPECT_EQ(changes[0].from, SensorState::ok);
  EXPECT_EQ(changes[0].to, SensorState::degraded);
  EXPECT_EQ(changes[0].time.mono_ns - t0, 10 * kNsPerMs);  // end of the first attempt
  EXPECT_EQ(changes[1].to, SensorState::faulted);
  EXPECT_EQ(changes[1].time.mono_ns - t0, 30 * kNsPerMs);  // end of the third
  EXPECT_NE(changes[1].reason.find("3 consecutive failures"), std::string::npos);
  EXPECT_NE(changes[1].reason.find("timeout"), std::string::npos);
}

TEST(PollerState, PersistenceCountsOnlyConsecutiveFailures) {
  // faulted_after = 4: three failures, a success and three more never fault the sensor; the
  // fourth in a row does, at exactly that attempt.
  VirtualClock clock;
  PollerOptions opt;
  opt.transaction_deadline_ms = 10;
  opt.degraded_after = 2;
  opt.faulted_after = 4;
  opt.retries_per_cycle = 0;
  FakeBus* bus = nullptr;
  SensorPlan p;
  p.interval_ms = 100;
  auto poller = make(bus, opt, {p}, {"s"}, &clock);
  const Mode script[] = {Mode::error, Mode::error, Mode::error, Mode::answer,
                         Mode::error, Mode::error, Mode::error, Mode::error};
  bus->at(0).mode = script[0];
  const MonoTime t0 = clock.now();
  poller->start();
  const auto at_attempt = [&](int k) { return t0 + k * 100ms + 1ms; };
  std::vector<SensorState> seen;
  for (int k = 0; k < 8; ++k) {
    bus->at(0).mode = script[k];  // the poller sleeps until attempt k
    ASSERT_TRUE(clock.run_until(at_attempt(k), kPollerThread));  // attempt k is over
    seen.push_back(poller->status()[0].state);
  }
  test::stop_in_virtual_time(*poller, clock);
  const std::vector<SensorState> want = {
      SensorState::ok, SensorState::degraded, SensorState::degraded, SensorState::ok,
      SensorState::ok, SensorState::degraded, SensorState::degraded, SensorState::faulted};
  EXPECT_EQ(seen, want);
  EXPECT_EQ(bus->calls_of(0).size(), 8u);
  EXPECT_EQ(poller->status()[0].failures, 7u);
  EXPECT_EQ(poller->status()[0].readings, 1u);
}

TEST(PollerState, FaultedSensorRecoversAutomatically) {
  VirtualClock clock;
  PollerOptions opt;
  opt.transaction_deadline_ms = 10;
  opt.faulted_after = 2;
  opt.backoff_initial_ms = 30;
  opt.backoff_max_ms = 60;
  FakeBus* bus = nullptr;
  SensorPlan p;
  p.interval_ms = 20;
  auto poller = make(bus, opt, {p}, {"s"}, &clock);
  bus->at(0).mode = Mode::error;
  poller->start();
  ASSERT_TRUE(clock.run_for(200ms, kPollerThread));
  EXPECT_EQ(poller->status()[0].state, SensorState::faulted);
  EXPECT_EQ(poller->status()[0].backoff_ms, 60);
  bus->at(0).mode = Mode::answer;
  const std::int64_t t_fixed = to_mono_ns(clock.now());
  // Recovery comes with the next attempt: at most one maximal back-off (60 ms) away, plus the
  // fake's 0.5 ms answer.
  ASSERT_TRUE(clock.run_for(60ms + 1ms, kPollerThread));
  const auto st = poller->status()[0];
  EXPECT_EQ(st.state, SensorState::ok);
  EXPECT_EQ(st.consecutive_failures, 0);
  ASSERT_TRUE(clock.run_for(100ms, kPollerThread));
  test::stop_in_virtual_time(*poller, clock);
  const auto calls = bus->calls_of(0);
  const auto first_ok =
      std::find_if(calls.begin(), calls.end(), [](const auto& c) { return c.ok; });
  ASSERT_NE(first_ok, calls.end());
  EXPECT_LE(first_ok->start_ns - t_fixed, 60 * kNsPerMs);
  std::vector<RawReading> rs;
  poller->readings().drain(rs);
  ASSERT_GE(rs.size(), 2u);
  EXPECT_NE(rs.front().quality & kQualityRecovered, 0u);
  for (std::size_t k = 1; k < rs.size(); ++k) EXPECT_EQ(rs[k].quality, kQualityOk);
  // Back at its interval once ok: good readings every 20 ms.
  for (std::size_t k = 1; k < rs.size(); ++k)
    EXPECT_EQ(rs[k].time.mono_ns - rs[k - 1].time.mono_ns, 20 * kNsPerMs) << "reading " << k;
  const auto changes = events_of(*poller, EventKind::state_change);
  ASSERT_EQ(changes.size(), 3u);
  EXPECT_EQ(changes[2].from, SensorState::faulted);
  EXPECT_EQ(changes[2].to, SensorState::ok);
  EXPECT_NE(changes[2].reason.find("recovered"), std::string::npos);
}

TEST(PollerState, OutputIsAnnouncedOncePerBurst) {
  // Four sensors due together: the consumer's wake-up source is notified once per cycle,
  // after the fourth reading, not once per reading (the daemon's pipeline thread sleeps on
  // it: one wake-up per burst, issue 12 "Wake-ups").
  VirtualClock clock;
  Wakeup output;
  PollerOptions opt;
  opt.output_ready = &output;
  FakeBus* bus = nullptr;
  std::vector<SensorPlan> plans(4);
  for (std::size_t i = 0; i < plans.size(); ++i) plans[i].bus_index = i;
  auto poller = make(bus, opt, plans, {"a", "b", "c", "d"}, &clock);
  const MonoTime t0 = clock.now();
  poller->start();
  int wakeups = 0;
  for (int cycle = 0; cycle < 5; ++cycle) {
    ASSERT_TRUE(clock.run_until(t0 + cycle * 1000ms + 500ms, kPollerThread));
    // The poller sleeps: it has announced the burst, and only once.
    if (clock.wait_until(clock.now(), output)) ++wakeups;
    EXPECT_EQ(poller->readings().size(), 4u) << "cycle " << cycle;
    std::vector<RawReading> rs;
    poller->readings().drain(rs);
  }
  test::stop_in_virtual_time(*poller, clock);
  EXPECT_EQ(wakeups, 5);
}

TEST(PollerState, CarriedScheduleSurvivesARebuild) {
  // A reload rebuilds the poller: with the previous one's status carried over, a sensor whose
  // settings are unchanged keeps its due time and counters (issue 17 items 8 and 9); without,
  // every sensor would be polled at once, 30 ms after its last poll instead of 1 s.
  VirtualClock clock;
  PollerOptions opt;
  FakeBus* bus = nullptr;
  SensorPlan a, b;
  a.interval_ms = b.interval_ms = 1000;
  b.bus_index = 1;
  auto first = make(bus, opt, {a, b}, {"kept", "changed"}, &clock);
  const std::int64_t t0 = to_mono_ns(clock.now());  // as the calls' mono_ns
  first->start();
  ASSERT_TRUE(clock.run_for(2030ms, kPollerThread));  // polls at 0, 1000, 2000 ms
  test::stop_in_virtual_time(*first, clock);
  std::vector<SensorCarry> carry;
  for (const auto& st : first->status()) carry.push_back({st, st.id == "kept"});
  ASSERT_EQ(carry[0].status.readings, 3u);

  FakeBus* bus2 = nullptr;
  auto second = make(bus2, opt, {a, b}, {"kept", "changed"}, &clock);
  second->carry_over(carry);
  const std::int64_t t_reload = to_mono_ns(clock.now());
  second->start();
  ASSERT_TRUE(clock.run_for(1500ms, kPollerThread));
  test::stop_in_virtual_time(*second, clock);
  const auto kept = bus2->calls_of(0);
  ASSERT_EQ(kept.size(), 1u);
  EXPECT_EQ(kept[0].start_ns - t0, 3000 * kNsPerMs);  // its anchored schedule goes on
  const auto changed = bus2->calls_of(1);
  ASSERT_FALSE(changed.empty());
  EXPECT_LE(changed[0].start_ns - t_reload, kNsPerMs);  // its settings changed: due at once
  const auto st = second->status();
  EXPECT_EQ(st[0].readings, 4u);                   // 3 before the rebuild, 1 after
  EXPECT_EQ(st[1].readings, 3u + changed.size());  // counters carried even so
}

TEST(PollerState, BadValuesAreFlaggedNotPassedAsGood) {
  PollerOptions opt;
  opt.retries_per_cycle = 0;
  opt.faulted_after = 100;
  FakeBus* bus = nullptr;
  SensorPlan p;
  p.interval_ms = 0;
  p.limits.min_deg = -30.0;
  p.limits.max_deg = 30.0;
  p.limits.max_step_deg = 0.5;
  auto poller = make(bus, opt, {p}, {"s"});
  const auto step = [&] { poller->run_once(mono_now()); };
  step();  // good: x 1.0
  bus->at(0).mode = Mode::nan;
  step();
  bus->at(0).mode = Mode::out_of_range;  // x 200 > 30
  step();
  bus->at(0).mode = Mode::answer;
  bus->at(0).x_deg = 5.0;  // a 4 deg step: impossible
  step();
  bus->at(0).x_deg = 1.1;
  step();
  std::vector<RawReading> rs;
  poller->readings().drain(rs);
  ASSERT_EQ(rs.size(), 5u);
  EXPECT_EQ(rs[0].quality, kQualityOk);
  EXPECT_NE(rs[1].quality & kQualityNonFinite, 0u);
  EXPECT_NE(rs[2].quality & kQualityOutOfRange, 0u);
  EXPECT_NE(rs[3].quality & kQualityJump, 0u);
  for (std::size_t k = 1; k < 4; ++k) EXPECT_NE(rs[k].quality & kQualityBadMask, 0u);
  EXPECT_EQ(rs[4].quality & kQualityBadMask, 0u);
  const auto st = poller->status()[0];
  EXPECT_EQ(st.flagged, 3u);
  EXPECT_EQ(st.failures, 2u);  // NaN and out of range count against the sensor; a jump not
  const auto changes = events_of(*poller, EventKind::state_change);
  ASSERT_EQ(changes.size(), 2u);  // ok -> degraded (NaN), degraded -> ok
  EXPECT_NE(changes[0].reason.find("non-finite"), std::string::npos);
}

TEST(Validator, SustainedStepBecomesTheNewLevel) {
  ValidationLimits lim;
  lim.max_step_deg = 0.1;
  lim.rebaseline_after = 3;
  ReadingValidator v(lim);
  RawReading r;
  r.x_deg = 0.0;
  EXPECT_EQ(v.check(r), Verdict::good);
  r.x_deg = 2.0;
  for (int k = 0; k < 2; ++k) {
    RawReading c = r;
    EXPECT_EQ(v.check(c), Verdict::flagged);
    EXPECT_EQ(c.quality, kQualityJump);
  }
  RawReading c = r;
  EXPECT_EQ(v.check(c), Verdict::rebaselined);
  EXPECT_EQ(c.quality, kQualityOk);
  RawReading d = r;
  d.x_deg = 2.05;
  EXPECT_EQ(v.check(d), Verdict::good);
}

TEST(Validator, RateAllowanceGrowsWithTime) {
  ValidationLimits lim;
  lim.max_step_deg = 0.1;
  lim.max_rate_deg_per_s = 1.0;
  ReadingValidator v(lim);
  RawReading r;
  r.time.mono_ns = 0;
  EXPECT_EQ(v.check(r), Verdict::good);
  r.time.mono_ns = 2 * kNsPerS;
  r.x_deg = 2.0;  // allowed 0.1 + 2 * 1.0
  EXPECT_EQ(v.check(r), Verdict::good);
  r.time.mono_ns += kNsPerS / 10;
  r.x_deg = 3.0;  // allowed 0.2
  EXPECT_EQ(v.check(r), Verdict::flagged);
}

}  // namespace
}  // namespace plumb::poller
