// SPDX-License-Identifier: Apache-2.0
// Rollups maintained incrementally equal a recomputation from raw samples, also after
// re-correction of a range.
#include "plumb/storage/rollup.hpp"

#include <gtest/gtest.h>

#include <map>
#include <random>

#include "plumb/reading.hpp"
#include "plumb/storage/reader.hpp"
#include "plumb/storage/writer.hpp"
#include "rollup_check.hpp"
#include "test_util.hpp"

namespace plumb::storage {
namespace {

using namespace std::chrono_literals;
using test::expect_rollups_match_raw;
using test::kSecondNs;
using test::kT0Ns;

TEST(StorageRollups, IncrementalEqualsRecomputedAlsoAfterRecorrection) {
  test::ScratchDir dir;
  WriterOptions o;
  o.db_path = dir.db();
  o.batch_max_items = 37;  // batches straddle bucket boundaries
  o.batch_max_delay = 5ms;
  o.rollup_flush_interval = 0ms;  // rollups written with every batch, so readable at once
  o.boot_id = "rollup-boot";
  o = test::without_retention(o);
  auto w = Writer::start(o);
  std::mt19937_64 rng(42);
  std::normal_distribution<double> noise(0.0, 0.003);
  std::uint64_t seq = 0;
  // 2.5 h of irregular samples (0.5..3.5 s apart), some without corrected values, some
  // flagged bad, and a few arriving late into an already-stored bucket.
  std::int64_t t = kT0Ns + 17 * kSecondNs;
  std::vector<Sample> late;
  for (int i = 0; i < 4000; ++i) {
    Sample s;
    s.sensor_id = "s1";
    s.time = {t, t - kT0Ns, false};
    s.x_deg = 1.2 + noise(rng);
    s.y_deg = -0.7 + noise(rng);
    if (i % 5 != 0) s.corrected = CorrectedTilt{s.x_deg + 0.1, s.y_deg - 0.2, 0.5, 10.0, 1};
    if (i % 101 == 0) s.quality = kQualityJump;
    if (i % 333 == 0) s.quality |= kQualityStuck;  // suspect: still counted
    if (i % 250 == 7) {
      late.push_back(s);
    } else {
      seq = w->enqueue(s);
    }
    t += 500'000'000 + static_cast<std::int64_t>(rng() % 3'000'000'000ULL);
  }
  for (auto& s : late) seq = w->enqueue(s);
  ASSERT_TRUE(w->wait_committed(seq, 20s));
  auto r = Reader::open(dir.db());
  ASSERT_TRUE(r);
  expect_rollups_match_raw(*r, "s1");

  // Re-correct 40 minutes in the middle with a new calibration, removing some values.
  auto range = r->samples("s1", kT0Ns + 3000 * kSecondNs, kT0Ns + 5400 * kSecondNs);
  ASSERT_TRUE(range);
  ASSERT_GT(range->size(), 500u);
  std::vector<Recorrection> updates;
  for (std::size_t i = 0; i < range->size(); ++i) {
    const Sample& s = (*range)[i].sample;
    Recorrection u;
    u.utc_ns = s.time.utc_ns;
    if (i % 9 != 0) u.corrected = CorrectedTilt{s.x_deg - 0.3, s.y_deg + 0.05, 0.31, 200.0, 2};
    updates.push_back(u);
  }
  ASSERT_TRUE(w->recorrect("s1", updates).get());
  expect_rollups_match_raw(*r, "s1");
  auto one = r->samples("s1", updates[1].utc_ns, updates[1].utc_ns + 1);
  ASSERT_EQ(one->size(), 1u);
  EXPECT_EQ(one->front().sample.corrected->calibration_id, 2);
}

TEST(StorageRollups, AccumulatorMergeEqualsSequentialAdd) {
  AxisAcc all, a, b;
  for (int i = 0; i < 100; ++i) {
    const double v = std::sin(i * 0.37) + 5.0;
    all.add(v);
    (i < 37 ? a : b).add(v);
  }
  a.merge(b);
  EXPECT_EQ(a.n, all.n);
  EXPECT_NEAR(a.mean, all.mean, 1e-13);
  EXPECT_NEAR(a.m2, all.m2, 1e-11);
  EXPECT_EQ(a.min, all.min);
  EXPECT_EQ(a.max, all.max);
  EXPECT_EQ(bucket_start_s(-1, 60), -60);
  EXPECT_EQ(bucket_start_s(1'800'000'059 * kSecondNs, 60), 1'800'000'000);
  EXPECT_EQ(bucket_start_s(1'800'000'060 * kSecondNs, 60), 1'800'000'060);
}

}  // namespace
}  // namespace plumb::storage
