// SPDX-License-Identifier: Apache-2.0
// Poller overhead per scheduled poll against Bus::poll called directly, and queue throughput.
//
// The bus answers at once (no I/O), so the numbers are the cost of the poller's own work:
// choosing the due sensor, the deadline, the state machine, validation, the event-free
// success path and the queue push. Compare BM_PollerScheduledPoll with BM_BusPollDirect of
// the same run; the difference is the overhead.
#include <benchmark/benchmark.h>

#include <atomic>
#include <thread>

#include "plumb/drivers/driver.hpp"
#include "plumb/poller/bus_poller.hpp"
#include "plumb/time.hpp"

namespace {

using namespace plumb;

// A bus whose sensors answer immediately with a fixed reading.
class InstantBus final : public drivers::Bus {
 public:
  std::string_view protocol() const noexcept override { return "instant"; }
  drivers::DriverResult<std::size_t> add_sensor(const drivers::SensorOptions& o) override {
    sensors_.push_back(o);
    return sensors_.size() - 1;
  }
  std::size_t sensor_count() const noexcept override { return sensors_.size(); }
  const drivers::SensorOptions& sensor(std::size_t i) const override { return sensors_.at(i); }
  drivers::DriverStatus open() override { return {}; }
  void close() noexcept override {}
  bool is_open() const noexcept override { return true; }
  drivers::DriverResult<RawReading> poll(std::size_t i, MonoTime) override {
    RawReading r;
    r.sensor_id = sensors_[i].id;
    r.time = now();  // a real driver time-stamps each reply the same way
    r.x_deg = 1.0;
    r.y_deg = -2.0;
    return r;
  }

 private:
  std::vector<drivers::SensorOptions> sensors_;
};

std::unique_ptr<InstantBus> make_bus(int sensors) {
  auto bus = std::make_unique<InstantBus>();
  for (int k = 0; k < sensors; ++k) {
    drivers::SensorOptions o;
    o.id = "s" + std::to_string(k);
    (void)bus->add_sensor(o);
  }
  return bus;
}

void BM_BusPollDirect(benchmark::State& state) {
  auto bus = make_bus(static_cast<int>(state.range(0)));
  std::size_t i = 0;
  const auto n = static_cast<std::size_t>(state.range(0));
  for (auto _ : state) {
    auto r = bus->poll(i, mono_now() + Millis(300));
    benchmark::DoNotOptimize(r);
    i = (i + 1) % n;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_BusPollDirect)->Arg(1)->Arg(8);

void BM_PollerScheduledPoll(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  std::vector<poller::SensorPlan> plans(static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) {
    plans[static_cast<std::size_t>(k)].bus_index = static_cast<std::size_t>(k);
    plans[static_cast<std::size_t>(k)].interval_ms = 0;  // always due: one poll per run_once
    plans[static_cast<std::size_t>(k)].limits.max_step_deg = 1.0;  // the jump check runs too
  }
  poller::PollerOptions opt;
  opt.reading_queue_capacity = 4096;
  auto p = poller::BusPoller::create(make_bus(n), opt, plans).value();
  std::vector<RawReading> sink;
  sink.reserve(4096);
  std::uint64_t k = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(p->run_once(mono_now()));
    if (++k % 1024 == 0) {  // the consumer's share: draining what was queued
      sink.clear();
      p->readings().drain(sink);
    }
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["dropped"] = static_cast<double>(p->stats().readings_dropped);
}
BENCHMARK(BM_PollerScheduledPoll)->Arg(1)->Arg(8);

void BM_QueuePushPop(benchmark::State& state) {
  poller::BoundedQueue<RawReading> q(1024);
  RawReading r;
  r.sensor_id = "s0";
  for (auto _ : state) {
    q.try_push(r);
    benchmark::DoNotOptimize(q.try_pop());
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_QueuePushPop);

// One producer (the bus thread) and one consumer thread draining in batches.
void BM_QueueProducerConsumer(benchmark::State& state) {
  poller::BoundedQueue<RawReading> q(1024);
  std::atomic<bool> done{false};
  std::atomic<std::uint64_t> consumed{0};
  std::thread consumer([&] {
    std::vector<RawReading> batch;
    while (!done) {
      batch.clear();
      if (q.drain(batch, 256) == 0) {
        if (auto one = q.pop_for(std::chrono::milliseconds(1))) batch.push_back(std::move(*one));
      }
      consumed += batch.size();
    }
  });
  RawReading r;
  r.sensor_id = "s0";
  for (auto _ : state) benchmark::DoNotOptimize(q.try_push(r));
  done = true;
  consumer.join();
  state.SetItemsProcessed(state.iterations());
  state.counters["dropped_pct"] =
      100.0 * static_cast<double>(q.dropped()) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_QueueProducerConsumer)->UseRealTime();

}  // namespace
