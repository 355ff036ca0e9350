// SPDX-License-Identifier: Apache-2.0
// BusPoller power cycling on the fake GPIO line (order, timing, limit) and queue overflow.
#include <gtest/gtest.h>

#include <iostream>

#include "fake_bus.hpp"
#include "plumb/drivers/gpio.hpp"
#include "plumb/poller/bus_poller.hpp"

namespace plumb::poller {
namespace {

using test::FakeBus;
using test::Mode;

constexpr std::int64_t kSlackMs = 25;  // scheduling noise on a loaded 2-core machine

std::vector<PollerEvent> events_of(std::vector<PollerEvent>& all, EventKind kind) {
  std::vector<PollerEvent> out;
  for (auto& e : all)
    if (e.kind == kind) out.push_back(e);
  return out;
}

TEST(PollerPower, PowerCycleOrderTimingAndLimit) {
  drivers::FakeOutputLine line("pwr-bad", true);
  PollerOptions opt;
  opt.transaction_deadline_ms = 10;
  opt.retries_per_cycle = 0;
  opt.faulted_after = 100;
  PowerSwitchPlan sw;
  sw.line = &line;
  sw.cycle_after_failures = 3;
  sw.off_ms = 60;
  sw.settle_ms = 80;
  sw.min_interval_ms = 10'000;
  opt.power_switches.push_back(sw);

  auto owned = std::make_unique<FakeBus>();
  FakeBus* bus = owned.get();
  std::vector<SensorPlan> plans(2);
  plans[0].bus_index = bus->add("bad");
  plans[0].interval_ms = 20;
  plans[0].power_switch = 0;
  plans[1].bus_index = bus->add("good");
  plans[1].interval_ms = 20;
  auto made = BusPoller::create(std::move(owned), opt, plans);
  ASSERT_TRUE(made.has_value());
  auto& poller = **made;
  bus->at(0).mode = Mode::timeout;
  poller.start();
  test::sleep_ms(600);
  poller.stop();

  const auto changes = line.changes();
  const auto slack = test::slack_ns(bus->calls(), kSlackMs);
  ASSERT_EQ(changes.size(), 2u) << "one cycle only: the limit refuses the second";
  EXPECT_FALSE(changes[0].active);
  EXPECT_TRUE(changes[1].active);
  const auto off_ns = changes[1].mono_ns - changes[0].mono_ns;
  std::cout << "[ measure ] power off for " << static_cast<double>(off_ns) / 1e6
            << " ms (configured " << sw.off_ms << ")\n";
  EXPECT_GE(off_ns, sw.off_ms * kNsPerMs);
  EXPECT_LE(off_ns, sw.off_ms * kNsPerMs + slack);

  const auto bad = bus->calls_of(0);
  // Three failures, then nothing while off or settling, then polled again.
  std::size_t before = 0, during = 0, after = 0;
  std::int64_t first_after = 0;
  for (const auto& c : bad) {
    if (c.start_ns < changes[0].mono_ns)
      ++before;
    else if (c.start_ns < changes[1].mono_ns + sw.settle_ms * kNsPerMs)
      ++during;
    else if (after++ == 0)
      first_after = c.start_ns;
  }
  EXPECT_EQ(before, 3u);
  EXPECT_EQ(during, 0u);
  ASSERT_GT(after, 0u);
  const auto settle_ns = first_after - changes[1].mono_ns;
  std::cout << "[ measure ] first poll " << static_cast<double>(settle_ns) / 1e6
            << " ms after power on (settle " << sw.settle_ms << ")\n";
  EXPECT_GE(settle_ns, sw.settle_ms * kNsPerMs);
  EXPECT_LE(settle_ns, sw.settle_ms * kNsPerMs + slack);

  // The neighbour on the same bus kept its rate through the cycle.
  const auto good = bus->calls_of(1);
  EXPECT_LE(test::worst_gap_ns(good), (20 + opt.transaction_deadline_ms) * kNsPerMs + slack);

  std::vector<PollerEvent> all;
  poller.events().drain(all);
  const auto power = events_of(all, EventKind::power_cycle);
  ASSERT_GE(power.size(), 4u);
  EXPECT_NE(power[0].reason.find("power off for bad after 3 consecutive failures"),
            std::string::npos)
      << power[0].reason;
  EXPECT_NE(power[1].reason.find("power on"), std::string::npos);
  EXPECT_NE(power[2].reason.find("settled"), std::string::npos);
  EXPECT_NE(power[3].reason.find("refused"), std::string::npos);
  EXPECT_EQ(power.size(), 4u) << "the refusal is reported once";
  EXPECT_EQ(poller.status()[0].power_cycles, 1u);
}

TEST(PollerPower, FailedLineIsReportedAndNotHammered) {
  drivers::FakeOutputLine line("pwr", true);
  line.fail_next(1);
  PollerOptions opt;
  opt.transaction_deadline_ms = 5;
  opt.retries_per_cycle = 0;
  PowerSwitchPlan sw;
  sw.line = &line;
  sw.cycle_after_failures = 2;
  sw.min_interval_ms = 10'000;
  opt.power_switches.push_back(sw);
  auto owned = std::make_unique<FakeBus>();
  FakeBus* bus = owned.get();
  SensorPlan p;
  p.bus_index = bus->add("s");
  p.interval_ms = 0;
  p.power_switch = 0;
  auto poller = BusPoller::create(std::move(owned), opt, {p}).value();
  bus->at(0).mode = Mode::error;
  for (int k = 0; k < 10; ++k) poller->run_once(mono_now());
  EXPECT_TRUE(line.changes().empty());
  std::vector<PollerEvent> all;
  poller->events().drain(all);
  const auto power = events_of(all, EventKind::power_cycle);
  ASSERT_GE(power.size(), 1u);
  EXPECT_NE(power[0].reason.find("failed"), std::string::npos);
}

TEST(PollerQueue, SlowConsumerNeverBlocksTheBusAndOverflowIsReported) {
  PollerOptions opt;
  opt.reading_queue_capacity = 4;
  auto owned = std::make_unique<FakeBus>();
  FakeBus* bus = owned.get();
  SensorPlan p;
  p.bus_index = bus->add("fast");
  p.interval_ms = 2;
  auto poller = BusPoller::create(std::move(owned), opt, {p}).value();
  bus->at(0).latency_us = 100;
  poller->start();
  test::sleep_ms(200);  // nobody drains
  const auto calls_full = bus->calls_of(0).size();
  std::vector<RawReading> got;
  poller->readings().drain(got);
  test::sleep_ms(30);
  poller->stop();
  const auto calls = bus->calls_of(0);
  // The bus kept polling while the queue was full: no stall longer than scheduling noise.
  EXPECT_GE(calls_full, 30u);
  EXPECT_LE(test::worst_gap_ns(calls), (2 + 2 * kSlackMs) * kNsPerMs);
  EXPECT_EQ(got.size(), 4u);
  const auto stats = poller->stats();
  EXPECT_GE(stats.readings_dropped, calls_full - 4 - 2);
  std::vector<PollerEvent> all;
  poller->events().drain(all);
  const auto q = events_of(all, EventKind::queue_overflow);
  ASSERT_GE(q.size(), 2u);
  EXPECT_NE(q[0].reason.find("full (capacity 4)"), std::string::npos);
  EXPECT_NE(q[1].reason.find("readings dropped"), std::string::npos) << q[1].reason;
}

TEST(BoundedQueue, RejectsWhenFullAndKeepsOrder) {
  BoundedQueue<int> q(3);
  for (int k = 0; k < 5; ++k) q.try_push(k);
  EXPECT_EQ(q.dropped(), 2u);
  EXPECT_EQ(q.pushed(), 3u);
  EXPECT_EQ(*q.try_pop(), 0);
  EXPECT_TRUE(q.try_push(9));
  std::vector<int> rest;
  q.drain(rest);
  EXPECT_EQ(rest, (std::vector<int>{1, 2, 9}));
  EXPECT_FALSE(q.pop_for(std::chrono::milliseconds(1)).has_value());
}

}  // namespace
}  // namespace plumb::poller
