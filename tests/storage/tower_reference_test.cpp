// SPDX-License-Identifier: Apache-2.0
// Towers' reference epochs (docs/storage.md "tower_references", conventions.md §5): the
// writer command picks the stored values nearest the epoch, keeps every reference, records
// an event, survives a restart and works on a database migrated from an earlier version.
#include <gtest/gtest.h>

#include "plumb/storage/codec.hpp"
#include "plumb/storage/reader.hpp"
#include "plumb/storage/writer.hpp"
#include "test_util.hpp"

namespace plumb::storage {
namespace {

using namespace std::chrono_literals;
using test::kSecondNs;
using test::kT0Ns;
constexpr std::int64_t kTolNs = 600 * kSecondNs;

WriterOptions options(const std::filesystem::path& db) {
  WriterOptions o;
  o.db_path = db;
  o.boot_id = "tower-ref-boot";
  o.export_calibrations_json = false;
  return test::without_retention(o);
}

// Two levels and the top at minute m: level k tilts (0.01 m + k, -0.02 m) deg.
void enqueue_minute(Writer& w, int m) {
  for (int level = 0; level <= 2; ++level) {
    TowerValue v;
    v.tower_id = "t1";
    v.utc_ns = kT0Ns + m * 60 * kSecondNs;
    v.level = level;
    v.xt_deg = level == 0 ? 0.0 : 0.01 * m + level;
    v.yt_deg = level == 0 ? 0.0 : -0.02 * m;
    v.dx_t_m = 0.001 * m;
    ASSERT_TRUE(w.enqueue(v));
  }
}

TEST(StorageTowerReference, NearestValuesAreCopiedKeptAndSurviveRestart) {
  test::ScratchDir dir;
  {
    auto w = Writer::start(options(dir.db()));
    for (int m = 0; m < 5; ++m) enqueue_minute(*w, m);
    // 2 min 40 s: the minute-3 values are nearest (20 s away; minute 2 is 40 s away).
    auto f = w->set_tower_reference("t1", kT0Ns + 160 * kSecondNs, kTolNs, "uid 0 (root)");
    ASSERT_EQ(f.wait_for(10s), std::future_status::ready);
    auto ref = f.get();
    ASSERT_TRUE(ref) << ref.error().message;
    EXPECT_GT(ref->id, 0);
    EXPECT_EQ(ref->epoch_utc_ns, kT0Ns + 160 * kSecondNs);
    EXPECT_EQ(ref->values_utc_ns, kT0Ns + 180 * kSecondNs);
    EXPECT_EQ(ref->set_by, "uid 0 (root)");
    ASSERT_EQ(ref->levels.size(), 2u);  // the top (level 0) is not a level
    EXPECT_EQ(ref->levels[0].level, 1);
    EXPECT_NEAR(ref->levels[0].xt_deg, 1.03, 1e-9);
    EXPECT_NEAR(ref->levels[1].xt_deg, 2.03, 1e-9);
    EXPECT_NEAR(ref->levels[1].yt_deg, -0.06, 1e-9);

    // Further than the tolerance from every stored value: refused, nothing stored.
    auto far = w->set_tower_reference("t1", kT0Ns + 3600 * kSecondNs, kTolNs, "uid 0 (root)");
    ASSERT_EQ(far.wait_for(10s), std::future_status::ready);
    auto refused = far.get();
    ASSERT_FALSE(refused);
    EXPECT_EQ(refused.error().code & 0xff, SQLITE_NOTFOUND);
    EXPECT_NE(refused.error().message.find("within 600 s"), std::string::npos)
        << refused.error().message;
    auto other = w->set_tower_reference("t2", kT0Ns, kTolNs, "uid 0 (root)");
    ASSERT_EQ(other.wait_for(10s), std::future_status::ready);
    EXPECT_FALSE(other.get());  // another tower's values are not this one's

    auto second = w->set_tower_reference("t1", kT0Ns, kTolNs, "uid 1000 (tech)");
    ASSERT_EQ(second.wait_for(10s), std::future_status::ready);
    ASSERT_TRUE(second.get());
  }  // the writer stops: a restart reads what was committed
  auto r = Reader::open(dir.db());
  ASSERT_TRUE(r);
  auto all = r->tower_references("t1");
  ASSERT_TRUE(all);
  ASSERT_EQ(all->size(), 2u);  // history kept, oldest first
  EXPECT_EQ((*all)[0].values_utc_ns, kT0Ns + 180 * kSecondNs);
  auto current = r->tower_reference("t1");
  ASSERT_TRUE(current && *current);
  EXPECT_EQ((*current)->values_utc_ns, kT0Ns);
  EXPECT_EQ((*current)->set_by, "uid 1000 (tech)");
  EXPECT_NEAR((*current)->levels[0].xt_deg, 1.0, 1e-9);
  auto none = r->tower_reference("t2");
  ASSERT_TRUE(none);
  EXPECT_FALSE(*none);
  // One event per reference set, none for the refusals.
  auto ev = r->events(0, std::numeric_limits<std::int64_t>::max() / 2, 1000);
  ASSERT_TRUE(ev);
  int refs = 0;
  for (const auto& e : *ev) {
    if (e.event.kind != EventKind::tower_reference) continue;
    ++refs;
    EXPECT_NE(e.event.detail.find("tower t1 reference"), std::string::npos) << e.event.detail;
  }
  EXPECT_EQ(refs, 2);
  EXPECT_EQ(event_kind_from_string("tower_reference"), EventKind::tower_reference);
  // References are never overwritten.
  auto db = Db::open(dir.db().string(), SQLITE_OPEN_READWRITE);
  ASSERT_TRUE(db);
  EXPECT_FALSE(db->exec("UPDATE tower_references SET set_by='x'"));
}

TEST(StorageTowerReference, NearestValuesAndBucketMeansAreRead) {
  test::ScratchDir dir;
  auto w = Writer::start(options(dir.db()));
  for (int m = 0; m < 6; ++m) enqueue_minute(*w, m);
  w->flush();
  auto probe = w->set_tower_reference("t1", kT0Ns, kTolNs, "test");  // orders after the rows
  ASSERT_EQ(probe.wait_for(10s), std::future_status::ready);
  ASSERT_TRUE(probe.get());
  auto r = Reader::open(dir.db());
  ASSERT_TRUE(r);
  auto near = r->tower_values_near("t1", kT0Ns + 100 * kSecondNs, kTolNs);
  ASSERT_TRUE(near && *near);
  EXPECT_EQ((*near)->id, 0);
  EXPECT_EQ((*near)->values_utc_ns, kT0Ns + 120 * kSecondNs);
  EXPECT_NEAR((*near)->levels[1].xt_deg, 2.02, 1e-9);
  auto too_far = r->tower_values_near("t1", kT0Ns + 2000 * kSecondNs, kTolNs);
  ASSERT_TRUE(too_far);
  EXPECT_FALSE(*too_far);
  // Three-minute buckets: minutes 0-2 and 3-5, per-level means of the stored values.
  auto b = r->tower_buckets("t1", kT0Ns, kT0Ns + 360 * kSecondNs, 180 * kSecondNs);
  ASSERT_TRUE(b);
  ASSERT_EQ(b->size(), 2u);
  EXPECT_EQ((*b)[0].start_utc_ns, kT0Ns);
  EXPECT_EQ((*b)[0].count, 3);
  ASSERT_EQ((*b)[1].levels.size(), 2u);
  EXPECT_NEAR((*b)[1].levels[0].xt_deg, 1.04, 1e-9);   // mean of 1.03, 1.04, 1.05
  EXPECT_NEAR((*b)[1].levels[1].yt_deg, -0.08, 1e-9);  // mean of -0.06, -0.08, -0.10
}

// An earlier version's file gets the table on open (CREATE IF NOT EXISTS, no version bump)
// and a reference can be set on it (the fixture's tower row is the top only, level 0).
TEST(StorageTowerReference, WorksOnAMigratedDatabase) {
  const std::filesystem::path fixture = std::filesystem::path(PLUMB_STORAGE_FIXTURES) / "v1.db";
  test::ScratchDir dir;
  std::filesystem::copy_file(fixture, dir.db());
  auto w = Writer::start(options(dir.db()));
  ASSERT_TRUE(w->enqueue(TowerValue{"tower-a", kT0Ns + kSecondNs, 1, 0.01, 0.02, 0, 0, 0, 0}));
  auto f = w->set_tower_reference("tower-a", kT0Ns, kTolNs, "test");
  ASSERT_EQ(f.wait_for(10s), std::future_status::ready);
  auto ref = f.get();
  ASSERT_TRUE(ref) << ref.error().message;
  EXPECT_EQ(ref->values_utc_ns, kT0Ns + kSecondNs);
  ASSERT_EQ(ref->levels.size(), 1u);
  EXPECT_NEAR(ref->levels[0].yt_deg, 0.02, 1e-9);
}

}  // namespace
}  // namespace plumb::storage
