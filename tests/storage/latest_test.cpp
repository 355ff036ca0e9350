// SPDX-License-Identifier: Apache-2.0
// Reader::latest on the time-clustered samples table (docs/storage.md §5 "latest"): found in
// the unflushed tail, through a sensor's rollup mark when it is silent, for a sensor with
// bad-quality last samples, a sensor with no samples, and after a wall-clock step back.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <thread>

#include "plumb/reading.hpp"
#include "plumb/storage/bulk.hpp"
#include "plumb/storage/reader.hpp"
#include "plumb/storage/writer.hpp"
#include "test_util.hpp"

namespace plumb::storage {
namespace {

using namespace std::chrono_literals;
using namespace test;  // tests/storage/test_util.hpp

constexpr std::int64_t kHistoryS = 3 * 3600;  // bulk history: 3 h at 1 Hz, flushed often

// The answer of the unbounded query latest() used before (the oracle): newest utc_ns.
std::optional<std::int64_t> newest_utc_ns(const std::filesystem::path& db, const char* sensor) {
  sqlite3* h = nullptr;
  EXPECT_EQ(sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  EXPECT_EQ(sqlite3_prepare_v2(h,
                               "SELECT MAX(utc_ns) FROM samples WHERE sensor=(SELECT id FROM "
                               "sensors WHERE name=?1)",
                               -1, &st, nullptr),
            SQLITE_OK);
  sqlite3_bind_text(st, 1, sensor, -1, SQLITE_STATIC);
  std::optional<std::int64_t> out;
  if (sqlite3_step(st) == SQLITE_ROW && sqlite3_column_type(st, 0) != SQLITE_NULL)
    out = sqlite3_column_int64(st, 0);
  sqlite3_finalize(st);
  sqlite3_close(h);
  return out;
}

// Loads 3 h of history with a rollup flush every 1,000 rows:
//  "a", "b": polled all along; "quiet": silent after 10 min (many flushes ago);
//  "bad": its last 20 min are bad-quality (stored, never rolled up); "nan": last 20 min have
//  non-finite axes.
void load_history(const std::filesystem::path& db) {
  auto bulk = BulkLoader::open(db, "bulk-boot", 1000);
  ASSERT_TRUE(bulk) << bulk.error().message;
  for (std::int64_t i = 0; i < kHistoryS; ++i) {
    for (const char* s : {"a", "b"}) {
      ASSERT_TRUE((*bulk)->add(make_sample(s, i)));
    }
    if (i < 600) {
      ASSERT_TRUE((*bulk)->add(make_sample("quiet", i)));
    }
    if (i < 3600) {
      Sample bad = make_sample("bad", i);
      if (i >= 2400) bad.quality |= kQualityJump;
      ASSERT_TRUE((*bulk)->add(bad));
      Sample nan = make_sample("nan", i);
      if (i >= 2400) {
        nan.x_deg = std::nan("");
        nan.y_deg = std::nan("");
        nan.quality |= kQualityNonFinite;
      }
      ASSERT_TRUE((*bulk)->add(nan));
    }
  }
  ASSERT_TRUE((*bulk)->finish());
}

void expect_latest(Reader& r, const std::filesystem::path& db, const char* sensor,
                   std::optional<std::int64_t> want_utc_ns) {
  ASSERT_EQ(newest_utc_ns(db, sensor), want_utc_ns) << sensor << ": test set-up";
  auto got = r.latest(sensor);
  ASSERT_TRUE(got) << got.error().message;
  if (!want_utc_ns) {
    EXPECT_FALSE(got->has_value()) << sensor;
    return;
  }
  ASSERT_TRUE(got->has_value()) << sensor;
  EXPECT_EQ((*got)->sample.time.utc_ns, *want_utc_ns) << sensor;
  EXPECT_EQ((*got)->sample.sensor_id, sensor);
}

// Waits for a commit without wait_committed(), which would also flush the rollups.
void wait_stored(const Writer& w, std::uint64_t seq) {
  for (int i = 0; i < 10'000 && w.committed_seq() < seq; ++i) std::this_thread::sleep_for(1ms);
  ASSERT_GE(w.committed_seq(), seq);
}

WriterOptions tail_options(const std::filesystem::path& db) {
  WriterOptions o = test::batched_options(db, "tail-boot", 20ms);
  o.rollup_flush_interval = std::chrono::hours(24);  // the tail stays unflushed
  o.rollup_flush_samples = 1'000'000;
  return o;
}

TEST(StorageLatest, TailSilentBadQualityAndEmptySensors) {
  test::ScratchDir dir;
  load_history(dir.db());
  const std::int64_t end = kHistoryS;
  {
    auto w = Writer::start(tail_options(dir.db()));
    ASSERT_TRUE(w);
    SensorInfo empty;
    empty.sensor_id = "empty";  // configured, never sampled
    empty.state = "offline";
    ASSERT_TRUE(w->enqueue(empty));
    std::uint64_t last = 0;
    for (std::int64_t i = end; i < end + 120; ++i) {
      last = w->enqueue(make_sample("a", i));
      if (i < end + 60) last = w->enqueue(make_sample("b", i));
      if (i >= end + 100) last = w->enqueue(make_sample("fresh", i));  // a new sensor
    }
    wait_stored(*w, last);
    auto r = Reader::open(dir.db());
    ASSERT_TRUE(r) << r.error().message;
    // (a) in the unflushed tail, including a sensor that has never been flushed.
    expect_latest(*r, dir.db(), "a", kT0Ns + (end + 119) * kSecondNs);
    expect_latest(*r, dir.db(), "b", kT0Ns + (end + 59) * kSecondNs);
    expect_latest(*r, dir.db(), "fresh", kT0Ns + (end + 119) * kSecondNs);
    // (b) silent for 2 h 50 min: ~15 flushes and ~30,000 other rows ago.
    expect_latest(*r, dir.db(), "quiet", kT0Ns + 599 * kSecondNs);
    // (d) last samples bad-quality or non-finite: stored, not rolled up, still found.
    expect_latest(*r, dir.db(), "bad", kT0Ns + 3599 * kSecondNs);
    expect_latest(*r, dir.db(), "nan", kT0Ns + 3599 * kSecondNs);
    auto bad = r->latest("bad");
    ASSERT_TRUE(bad && bad->has_value());
    EXPECT_NE((*bad)->sample.quality & kQualityJump, 0u);
    // (c) no samples: known sensor and unknown name.
    expect_latest(*r, dir.db(), "empty", std::nullopt);
    expect_latest(*r, dir.db(), "nope", std::nullopt);

    // A wall clock stepped back 2 h (behind the last flush): "quiet" samples again, stamped
    // after its mark but long before the tail; the sample is unflushed and must be found.
    Sample stepped = make_sample("quiet", end - 7200);
    stepped.time.mono_ns = make_sample("a", end + 130).time.mono_ns;
    wait_stored(*w, w->enqueue(stepped));
    expect_latest(*r, dir.db(), "quiet", kT0Ns + (end - 7200) * kSecondNs);
    expect_latest(*r, dir.db(), "a", kT0Ns + (end + 119) * kSecondNs);
    w->stop();
  }
  // After the orderly stop every mark is flushed: the same answers through the marks.
  auto r = Reader::open(dir.db());
  ASSERT_TRUE(r);
  expect_latest(*r, dir.db(), "a", kT0Ns + (end + 119) * kSecondNs);
  expect_latest(*r, dir.db(), "fresh", kT0Ns + (end + 119) * kSecondNs);
  expect_latest(*r, dir.db(), "quiet", kT0Ns + (end - 7200) * kSecondNs);
  expect_latest(*r, dir.db(), "bad", kT0Ns + 3599 * kSecondNs);
  expect_latest(*r, dir.db(), "nan", kT0Ns + 3599 * kSecondNs);
  expect_latest(*r, dir.db(), "empty", std::nullopt);
}

}  // namespace
}  // namespace plumb::storage
