// SPDX-License-Identifier: Apache-2.0
// BusPoller scheduling: rates under a timing-out neighbour, end-of-cycle retries, creation checks.
#include <gtest/gtest.h>

#include <atomic>
#include <iostream>
#include <mutex>
#include <thread>
#include <vector>

#include "fake_bus.hpp"
#include "plumb/poller/bus_poller.hpp"

namespace plumb::poller {
namespace {

using namespace std::chrono_literals;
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
  ASSERT_TRUE(clock.run_for(1500ms, kPollerThread));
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

TEST(PollerSchedule, TheBusPauseIsKeptInThePollersOwnSleep) {
  // A bus that keeps a 5 ms silence after each transaction (inter_request_pause_ms, docs/
  // docs/devices.md "Between transactions"): four sensors due together are polled back to back,
  // each request at least the pause after the previous reply, never earlier; the poller
  // waits for it on its clock (the fake bus does not sleep for it), each transaction still
  // gets its whole deadline, and the consumer is told once per burst, not once per pause.
  VirtualClock clock;
  Wakeup output;
  PollerOptions opt;
  opt.transaction_deadline_ms = 50;
  opt.output_ready = &output;
  auto rig = make_rig({"a", "b", "c", "d"}, {1000, 1000, 1000, 1000}, opt, &clock);
  const std::int64_t pause_ns = 5 * kNsPerMs;
  rig.bus->pause_us = pause_ns / 1000;
  const MonoTime t0 = clock.now();
  rig.poller->start();
  int announced = 0;
  for (int cycle = 0; cycle < 3; ++cycle) {
    ASSERT_TRUE(clock.run_until(t0 + cycle * 1000ms + 500ms, kPollerThread));
    if (clock.wait_until(clock.now(), output)) ++announced;
    EXPECT_EQ(rig.poller->readings().size(), 4u) << "cycle " << cycle;
    std::vector<RawReading> rs;
    rig.poller->readings().drain(rs);
  }
  test::stop_in_virtual_time(*rig.poller, clock);
  EXPECT_EQ(announced, 3);
  EXPECT_EQ(rig.bus->early_calls(), 0u);
  const auto calls = rig.bus->calls();
  ASSERT_EQ(calls.size(), 12u);
  for (std::size_t k = 0; k < calls.size(); ++k) {
    EXPECT_EQ(calls[k].deadline_ns - calls[k].start_ns, opt.transaction_deadline_ms * kNsPerMs);
    if (k % 4 == 0) continue;  // the first of a burst: due 1 s after the previous burst
    // In virtual time the poller sends exactly when the pause ends.
    EXPECT_EQ(calls[k].start_ns, calls[k - 1].end_ns + pause_ns) << "call " << k;
  }
}

// A consumer thread that counts its wake-ups on `output` and the virtual time of each.
struct Consumer {
  Consumer(VirtualClock& clock, Wakeup& output)
      : output_(output), thread([this, &clock, &output] {
          while (!stop.load()) {
            if (!clock.wait_until(Clock::kForever, output)) continue;
            std::lock_guard lock(mu);
            wakes.push_back(clock.now());
          }
        }) {}
  ~Consumer() {
    stop = true;
    output_.notify();
    thread.join();
  }
  std::vector<MonoTime> times() {
    std::lock_guard lock(mu);
    return wakes;
  }
  Wakeup& output_;
  std::atomic<bool> stop{false};
  std::mutex mu;
  std::vector<MonoTime> wakes;
  std::thread thread;
};

TEST(PollerSchedule, BusesSharingAConsumerAnnounceOncePerRound) {
  // Two buses whose schedules start together and whose consumer (the daemon's pipeline) is
  // one: it is told once per cycle, by the bus whose burst ends last, not once per bus
  // (issue 12 "Wake-ups").
  VirtualClock clock;
  Wakeup output;
  PollerOptions opt;
  opt.output_ready = &output;
  auto fast = make_rig({"a1", "a2"}, {1000, 1000}, opt, &clock);
  auto slow = make_rig({"b1", "b2"}, {1000, 1000}, opt, &clock);
  for (std::size_t i : {0u, 1u}) slow.bus->at(i).latency_us = 30'000;
  const MonoTime t0 = clock.now();
  fast.poller->start();
  slow.poller->start();
  std::vector<MonoTime> wakes;
  {
    Consumer consumer(clock, output);
    ASSERT_TRUE(clock.run_until(t0 + 3500ms, 3));
    wakes = consumer.times();
    // Read before stopping: stopping one poller in virtual time lets the other run on.
    EXPECT_EQ(fast.poller->readings().size() + slow.poller->readings().size(), 16u);
  }
  test::stop_in_virtual_time(*fast.poller, clock);
  test::stop_in_virtual_time(*slow.poller, clock);
  ASSERT_EQ(wakes.size(), 4u);  // cycles at 0, 1, 2 and 3 s
  for (std::size_t k = 0; k < wakes.size(); ++k) {
    // The slow bus's burst: two 30 ms transactions.
    EXPECT_EQ(wakes[k] - t0, static_cast<int>(k) * 1000ms + 60ms) << "cycle " << k;
  }
}

TEST(PollerSchedule, OutputWaitsForABusyNeighbourAtMostASecond) {
  // One bus's burst lasts 1.5 s (fifteen 100 ms transactions): the other bus's reading,
  // queued at the start, is announced after at most 1 s plus one of those transactions,
  // not at the end of the long burst.
  VirtualClock clock;
  Wakeup output;
  PollerOptions opt;
  opt.output_ready = &output;
  opt.transaction_deadline_ms = 200;
  auto quick = make_rig({"q"}, {5000}, opt, &clock);
  std::vector<std::string> ids;
  for (int i = 0; i < 15; ++i) ids.push_back("s" + std::to_string(i));
  auto busy = make_rig(ids, std::vector<std::int64_t>(ids.size(), 5000), opt, &clock);
  for (std::size_t i = 0; i < ids.size(); ++i) busy.bus->at(i).latency_us = 100'000;
  const MonoTime t0 = clock.now();
  quick.poller->start();
  busy.poller->start();
  std::vector<MonoTime> wakes;
  {
    Consumer consumer(clock, output);
    ASSERT_TRUE(clock.run_until(t0 + 2000ms, 3));
    wakes = consumer.times();
  }
  test::stop_in_virtual_time(*quick.poller, clock);
  test::stop_in_virtual_time(*busy.poller, clock);
  ASSERT_EQ(wakes.size(), 2u);
  EXPECT_GE(wakes[0] - t0, 1000ms);
  EXPECT_LE(wakes[0] - t0, 1100ms + 1ms);
  EXPECT_EQ(wakes[1] - t0, 1500ms);  // the long burst's end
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
  ASSERT_TRUE(clock.run_for(450ms, kPollerThread));  // three cycles: 0, 200, 400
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
  ASSERT_TRUE(clock.run_for(600ms, kPollerThread));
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
  for (int i = 0; i < 5; ++i) rig.poller->run_once(mono_now());
  EXPECT_EQ(rig.bus->calls().size(), 5u);
  EXPECT_EQ(rig.poller->readings().size(), 5u);
  EXPECT_TRUE(drain_events(*rig.poller).empty());
}

}  // namespace
}  // namespace plumb::poller
