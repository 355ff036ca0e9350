// SPDX-License-Identifier: Apache-2.0
// The durability window (docs/storage.md §3): samples commit at the window, events and
// calibration commands at once, with everything queued before them.
#include <gtest/gtest.h>

#include <chrono>
#include <functional>
#include <thread>

#include "plumb/storage/reader.hpp"
#include "plumb/storage/writer.hpp"
#include "test_util.hpp"

namespace plumb::storage {
namespace {

using namespace std::chrono_literals;
using test::make_sample;

using test::wait_for;

WriterOptions window_options(const std::filesystem::path& db, std::chrono::milliseconds window) {
  WriterOptions o;
  o.db_path = db;
  o.batch_max_delay = window;
  o.boot_id = "window-boot";
  return test::without_retention(o);
}

TEST(StorageWindow, SamplesCommitNoEarlierThanTheWindow) {
  test::ScratchDir dir;
  auto w = Writer::start(window_options(dir.db(), 400ms));
  // The new database's boot event is the first commit.
  ASSERT_TRUE(wait_for([&] { return w->stats().batches >= 1; }, 10s));
  const auto b0 = w->stats().batches;
  const auto t0 = std::chrono::steady_clock::now();
  std::uint64_t seq = 0;
  for (int i = 0; i < 20; ++i) seq = w->enqueue(make_sample("s1", i));
  // Waiting without asking for a flush: the commit comes from the window.
  ASSERT_TRUE(wait_for([&] { return w->committed_seq() >= seq; }, 20s));
  EXPECT_GE(std::chrono::steady_clock::now() - t0, 400ms);
  EXPECT_EQ(w->stats().batches, b0 + 1) << "one commit for the whole window";
}

TEST(StorageWindow, EventsAndCalibrationsAreDurableAtOnceEvenWithALongWindow) {
  test::ScratchDir dir;
  auto w = Writer::start(window_options(dir.db(), std::chrono::hours(1)));
  ASSERT_TRUE(wait_for([&] { return w->stats().state == WriterState::healthy; }, 10s));
  std::uint64_t seq = 0;
  for (int i = 0; i < 50; ++i) seq = w->enqueue(make_sample("s1", i));
  EXPECT_EQ(w->committed_seq(), 0u) << "samples wait for the one-hour window";
  Event e;
  e.time = plumb::now();
  e.kind = EventKind::sensor_state;
  e.sensor_id = "s1";
  e.detail = "ok -> faulted: test";
  ASSERT_TRUE(w->enqueue(e));
  // The event commits at once, with every sample queued before it.
  ASSERT_TRUE(wait_for([&] { return w->committed_seq() >= seq; }, 20s));
  {
    auto r = Reader::open(dir.db());
    ASSERT_TRUE(r);
    auto ev = r->events(0, std::numeric_limits<std::int64_t>::max(), 100);
    ASSERT_TRUE(ev);
    EXPECT_TRUE(std::any_of(ev->begin(), ev->end(), [](const StoredEvent& s) {
      return s.event.kind == EventKind::sensor_state && s.event.sensor_id == "s1";
    }));
    EXPECT_EQ(r->samples("s1", 0, std::numeric_limits<std::int64_t>::max())->size(), 50u);
  }
  // A calibration (and its activation) is committed before its future is answered.
  for (int i = 50; i < 60; ++i) seq = w->enqueue(make_sample("s1", i));
  Calibration c;
  c.sensor_id = "s1";
  c.model = "bias";
  c.parameters = {{"bx_deg", 0.01, 0.001}};
  c.applied_by = "test";
  auto fut = w->add_calibration(c, true, "window test");
  ASSERT_EQ(fut.wait_for(20s), std::future_status::ready);
  auto id = fut.get();
  ASSERT_TRUE(id) << id.error().message;
  EXPECT_GE(w->committed_seq(), seq);
  auto r = Reader::open(dir.db());
  ASSERT_TRUE(r);
  EXPECT_EQ(*r->active_calibration("s1"), *id);
  EXPECT_EQ(r->samples("s1", 0, std::numeric_limits<std::int64_t>::max())->size(), 60u);
  // Nothing else was committed: further samples still wait for the window.
  const auto batches = w->stats().batches;
  w->enqueue(make_sample("s1", 60));
  EXPECT_EQ(w->stats().batches, batches);
}

}  // namespace
}  // namespace plumb::storage
