// BusPoller scheduling: rates under a timing-out neighbour, end-of-cycle retries, creation checks.
#include <gtest/gtest.h>

#include <iostream>

#include "fake_bus.hpp"
#include "plumb/poller/bus_poller.hpp"

namespace plumb::poller {
namespace {

using test::FakeBus;
using test::Mode;

// The schedules run in virtual time (plumb/clock.hpp): the poller's thread and the fake bus
// wait on one VirtualClock, which jumps ahead whenever the poller sleeps. The bounds are the
// schedule's own, with no allowance for a loaded machine.
constexpr std::size_t kPollerThread = 1;

struct Rig {
  FakeBus* bus = nullptr;
  std::unique_ptr<BusPoller> poller;
};

Rig make_rig(const std::vector<std::string>& ids, std::vector<std::int64_t> intervals_ms,
             PollerOptions opt, Clock* clock = nullptr) {
  auto bus = std::make_unique<FakeBus>(clock);
  opt.clock = clock;
  Rig rig;
  rig.bus = bus.get();
  std::vector<SensorPlan> plans;
  for (std::size_t i = 0; i < ids.size(); ++i) {
    SensorPlan p;
    p.bus_index = rig.bus->add(ids[i]);
    p.interval_ms = intervals_ms[i];
    plans.push_back(p);
  }
  auto made = BusPoller::create(std::move(bus), std::move(opt), std::move(plans));
  EXPECT_TRUE(made.has_value());
  rig.poller = std::move(*made);
  return rig;
}

std::vector<PollerEvent> drain_events(BusPoller& p) {
  std::vector<PollerEvent> out;
  p.events().drain(out);
  return out;
}

TEST(PollerSchedule, HealthySensorsKeepTheirRateBesideATimingOutNeighbour) {
  PollerOptions opt;
  opt.transaction_deadline_ms = 30;
  opt.faulted_after = 1000;  // stay degraded: the worst case, a deadline every cycle
  const std::int64_t interval_ms = 50;
  // The failing sensor first (it is polled before the others when due together) and with
  // another interval, so that the delay it causes varies from cycle to cycle.
  VirtualClock clock;
  auto rig = make_rig({"bad", "a", "b"}, {70, interval_ms, interval_ms}, opt, &clock);
  rig.bus->at(0).mode = Mode::timeout;
  rig.poller->start();
  ASSERT_TRUE(clock.run_for(1500 * kNsPerMs, kPollerThread));
  test::stop_in_virtual_time(*rig.poller, clock);

  const auto bound_ns = (interval_ms + opt.transaction_deadline_ms) * kNsPerMs;
  for (std::size_t i : {1u, 2u}) {
    const auto calls = rig.bus->calls_of(i);
    ASSERT_GE(calls.size(), 25u) << "sensor " << i;
    const auto worst = test::worst_gap_ns(calls);
    std::cout << "[ measure ] sensor " << i << ": " << calls.size() << " polls, worst gap "
              << static_cast<double>(worst) / 1e6 << " ms (bound interval " << interval_ms
              << " + deadline " << opt.transaction_deadline_ms << " ms)\n";
    EXPECT_LE(worst, bound_ns) << "sensor " << i;
    // Anchored schedule: the mean rate is the configured one; only the first and last polls'
    // delays (a deadline of the failing sensor plus the other healthy one's 0.5 ms answer)
    // move the mean, by at most (deadline + 1 ms) / (polls - 1).
    const double n = static_cast<double>(calls.size() - 1);
    const double mean_ms =
        static_cast<double>(calls.back().start_ns - calls.front().start_ns) / 1e6 / n;
    EXPECT_NEAR(mean_ms, static_cast<double>(interval_ms),
                static_cast<double>(opt.transaction_deadline_ms + 1) / n);
  }
  const auto bad = rig.bus->calls_of(0);
  ASSERT_FALSE(bad.empty());
  // Each attempt of the failing sensor was given exactly one transaction deadline.
  for (const auto& c : bad)
    EXPECT_LE(c.deadline_ns - c.start_ns, opt.transaction_deadline_ms * kNsPerMs);
  const auto st = rig.poller->status();
  EXPECT_EQ(st[0].state, SensorState::degraded);
  EXPECT_EQ(st[1].state, SensorState::ok);
  EXPECT_EQ(st[2].state, SensorState::ok);
  EXPECT_EQ(st[1].failures, 0u);
}

TEST(PollerSchedule, RetriesRunAtTheEndOfTheCycle) {
  PollerOptions opt;
  opt.transaction_deadline_ms = 10;
  opt.retries_per_cycle = 2;
  opt.faulted_after = 1000;
  VirtualClock clock;
  auto rig = make_rig({"bad", "good"}, {200, 200}, opt, &clock);
  rig.bus->at(0).mode = Mode::error;  // fails fast
  rig.poller->start();
  ASSERT_TRUE(clock.run_for(450 * kNsPerMs, kPollerThread));  // three cycles: 0, 200, 400
  test::stop_in_virtual_time(*rig.poller, clock);
  const auto calls = rig.bus->calls();
  ASSERT_EQ(calls.size(), 12u);
  // Each cycle: bad (primary), good, then bad's two retries.
  const std::vector<std::size_t> cycle = {0, 1, 0, 0};
  for (std::size_t k = 0; k < calls.size(); ++k)
    EXPECT_EQ(calls[k].index, cycle[k % 4]) << "call " << k;
  EXPECT_EQ(rig.poller->stats().retries, 6u);
}

TEST(PollerSchedule, ARetryNeverDelaysADueSensor) {
  PollerOptions opt;
  opt.transaction_deadline_ms = 40;
  opt.retries_per_cycle = 3;
  opt.faulted_after = 1000;
  // good falls due every 50 ms; a 40 ms retry fits only when the cycle left >= 40 ms idle.
  VirtualClock clock;
  auto rig = make_rig({"bad", "good"}, {50, 50}, opt, &clock);
  rig.bus->at(0).mode = Mode::timeout;
  rig.poller->start();
  ASSERT_TRUE(clock.run_for(600 * kNsPerMs, kPollerThread));
  test::stop_in_virtual_time(*rig.poller, clock);
  const auto good = rig.bus->calls_of(1);
  ASSERT_GE(good.size(), 11u);
  EXPECT_LE(test::worst_gap_ns(good), (50 + 40) * kNsPerMs);
  // After bad's primary (40 ms) only ~10 ms are idle before the next cycle: no retry fits.
  EXPECT_EQ(rig.poller->stats().retries, 0u);
}

TEST(PollerSchedule, CreateRejectsBadPlans) {
  auto bus = std::make_unique<FakeBus>();
  bus->add("a");
  SensorPlan p;
  p.bus_index = 3;
  auto r = BusPoller::create(std::move(bus), PollerOptions{}, {p});
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.error().message.find("index 3"), std::string::npos);

  auto bus2 = std::make_unique<FakeBus>();
  bus2->add("a");
  PollerOptions bad;
  bad.faulted_after = 0;
  EXPECT_FALSE(BusPoller::create(std::move(bus2), bad, {SensorPlan{}}).has_value());
  EXPECT_FALSE(BusPoller::create(nullptr, PollerOptions{}, {}).has_value());
}

TEST(PollerSchedule, RunOnceIsUsableWithoutAThread) {
  PollerOptions opt;
  auto rig = make_rig({"a"}, {0}, opt);
  for (int i = 0; i < 5; ++i) rig.poller->run_once(monotonic_ns());
  EXPECT_EQ(rig.bus->calls().size(), 5u);
  EXPECT_EQ(rig.poller->readings().size(), 5u);
  EXPECT_TRUE(drain_events(*rig.poller).empty());
}

}  // namespace
}  // namespace plumb::poller
