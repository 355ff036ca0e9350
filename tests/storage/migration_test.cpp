// SPDX-License-Identifier: Apache-2.0
// Forward migration from the committed fixture databases of earlier schema versions.
#include <gtest/gtest.h>

#include <atomic>
#include <memory>

#include "plumb/storage/reader.hpp"
#include "plumb/storage/schema.hpp"
#include "plumb/storage/writer.hpp"
#include "test_util.hpp"

namespace plumb::storage {
namespace {

using namespace std::chrono_literals;
constexpr std::int64_t kT0 = 1'765'000'000'000'000'000;

std::string schema_of(Db& db) {
  auto st = db.prepare("SELECT type, name, sql FROM sqlite_master ORDER BY type, name", false);
  std::string out;
  while (st->step() == SQLITE_ROW)
    out += st->col_text(0) + " " + st->col_text(1) + ": " + st->col_text(2) + "\n";
  return out;
}

// Every fixture version: copy, open with this build (migrating), check content and schema.
TEST(StorageMigration, FixturesOfEveryEarlierVersionMigrateForward) {
  for (int version = 1; version <= kSchemaVersion; ++version) {
    const std::filesystem::path fixture =
        std::filesystem::path(PLUMB_STORAGE_FIXTURES) / ("v" + std::to_string(version) + ".db");
    ASSERT_TRUE(std::filesystem::exists(fixture))
        << fixture << " missing: commit one per schema version";
    test::ScratchDir dir;
    std::filesystem::copy_file(fixture, dir.db());
    {
      auto raw = Db::open(dir.db().string(), SQLITE_OPEN_READONLY);
      ASSERT_EQ(*raw->query_int("PRAGMA user_version"), version);
    }
    WriterOptions o;
    o.db_path = dir.db();
    o.boot_id = "migration-boot";
    o.retention.raw_keep_s = 0;
    auto w = Writer::start(o);
    const auto seq = w->enqueue(
        Sample{"tower-a/level-1", {kT0 + 900'000'000'000LL, 5, false}, 1.0, 2.0, {}, {}, 0});
    ASSERT_TRUE(w->wait_committed(seq, 10s)) << w->stats().last_error;
    auto r = Reader::open(dir.db());
    ASSERT_TRUE(r);
    EXPECT_EQ(*r->db().query_int("PRAGMA user_version"), kSchemaVersion);
    EXPECT_EQ(*check_integrity(r->db(), false), "ok");
    auto s1 = r->samples("tower-a/level-1", kT0, kT0 + 1000'000'000'000LL);
    ASSERT_TRUE(s1);
    ASSERT_EQ(s1->size(), 181u);
    EXPECT_NEAR((*s1)[10].sample.x_deg, 0.11, 1e-9);
    EXPECT_EQ((*s1)[10].boot_id, "fixture-boot");
    EXPECT_EQ((*s1)[180].boot_id, "migration-boot");
    ASSERT_TRUE((*s1)[10].sample.corrected);
    auto s2 = r->samples("tower-a/level-2", kT0, kT0 + 1000'000'000'000LL);
    EXPECT_EQ(s2->size(), 181u);
    EXPECT_EQ(r->calibrations("tower-a/level-1")->size(), 1u);
    EXPECT_EQ(*r->active_calibration("tower-a/level-1"),
              r->calibrations("tower-a/level-1")->front().id);
    auto sessions = r->sessions("tower-a/level-1");
    ASSERT_EQ(sessions->size(), 1u);
    EXPECT_EQ(r->session_readings(sessions->front().id)->size(), 60u);
    EXPECT_EQ(r->tower_values("tower-a", kT0, kT0 + 1)->size(), 1u);
    EXPECT_EQ(r->rollups("tower-a/level-1", 60, kT0, kT0 + 1000'000'000'000LL)->size(), 4u);
    auto events = r->events(kT0, kT0 + 1);
    ASSERT_FALSE(events->empty());
    EXPECT_EQ(events->front().event.kind, EventKind::daemon_start);
    // The migrated schema is the schema a new database gets.
    test::ScratchDir fresh;
    OpenReport rep;
    auto f = open_for_writing(fresh.db(), {}, rep);
    ASSERT_TRUE(f);
    EXPECT_EQ(schema_of(r->db()), schema_of(*f));
  }
}

TEST(StorageMigration, NewerDatabaseIsRefusedAndLeftAlone) {
  test::ScratchDir dir;
  std::filesystem::copy_file(std::filesystem::path(PLUMB_STORAGE_FIXTURES) / "v1.db", dir.db());
  {
    auto raw = Db::open(dir.db().string(), SQLITE_OPEN_READWRITE);
    ASSERT_TRUE(raw->exec("PRAGMA user_version=99"));
  }
  WriterOptions o;
  o.db_path = dir.db();
  o.retry_interval = 20ms;
  o.retention.raw_keep_s = 0;
  auto retries = std::make_shared<std::atomic<int>>(0);
  o.on_retry_wait = [retries](auto) { retries->fetch_add(1); };
  auto w = Writer::start(o);
  const auto seq = w->enqueue(Sample{"x", {kT0, 1, false}, 1.0, 2.0, {}, {}, 0});
  // Waits for the refusal itself, not for a fixed time: three retries (from 20 ms, backing
  // off), none of which may commit the sample.
  ASSERT_TRUE(test::wait_for([&] { return retries->load() >= 3; }, 10s)) << w->stats().last_error;
  EXPECT_LT(w->committed_seq(), seq);
  EXPECT_EQ(w->stats().state, WriterState::faulted);
  EXPECT_NE(w->stats().last_error.find("newer"), std::string::npos) << w->stats().last_error;
  w.reset();
  auto raw = Db::open(dir.db().string(), SQLITE_OPEN_READONLY);
  EXPECT_EQ(*raw->query_int("PRAGMA user_version"), 99);  // not downgraded, not moved aside
}

}  // namespace
}  // namespace plumb::storage
