// SPDX-License-Identifier: Apache-2.0
// Power-cut test: the "powercut" VFS drops every unsynced write at a random moment; after
// reopening, every acknowledged sample is present and the database is consistent.
#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <iostream>
#include <random>
#include <thread>

#include "plumb/storage/schema.hpp"
#include "plumb/storage/writer.hpp"
#include "powercut_vfs.hpp"
#include "test_util.hpp"

namespace plumb::storage {
namespace {

using namespace std::chrono_literals;
using test::kT0Ns;

constexpr std::int64_t kRunSpanNs = 1'000'000'000'000;  // each run's samples in its own 1000 s

struct CutResult {
  std::uint64_t acked = 0;
  std::int64_t present = 0;  // acknowledged samples found after the cut
  std::string integrity;
};

// One power cycle: write for a random time, cut, stop the writer, power on, check. With
// after_first_ack the random time starts at the writer's first acknowledged commit.
CutResult cut_once(const std::filesystem::path& db, int run, std::mt19937& rng,
                   bool synchronous_full, bool after_first_ack = false) {
  WriterOptions o;
  o.db_path = db;
  o.vfs = test::kPowercutVfs;
  o.batch_max_items = 50;
  o.batch_max_delay = 2ms;
  o.retry_interval = 5ms;
  o.boot_id = "powercut-boot";
  o.synchronous_full = synchronous_full;
  o.export_calibrations_json = false;
  o = test::without_retention(o);
  auto w = Writer::start(o);
  std::atomic<bool> producing{true};
  std::thread producer([&] {
    for (std::int64_t i = 1; producing.load(); ++i) {
      Sample s = test::make_sample("pc", i, 1, 1'000'000);
      s.time.utc_ns = kT0Ns + run * kRunSpanNs + i * 1'000'000;
      w->enqueue(std::move(s));
      if (i % 20 == 0) std::this_thread::sleep_for(100us);
    }
  });
  if (after_first_ack) {
    const auto until = std::chrono::steady_clock::now() + 60s;
    while (w->committed_seq() == 0 && std::chrono::steady_clock::now() < until) {
      std::this_thread::sleep_for(1ms);
    }
  }
  // Half the cuts land inside the I/O path (after a random number of writes and syncs:
  // mid-commit, between a commit's write and its sync, mid-checkpoint), half at a random
  // moment from outside.
  const auto cuts_before = test::powercut_stats().cuts;
  if (rng() % 2 == 0) {
    test::powercut_arm(1 + rng() % 3000);
    const auto until = std::chrono::steady_clock::now() + 5s;
    while (test::powercut_stats().cuts == cuts_before && std::chrono::steady_clock::now() < until) {
      std::this_thread::sleep_for(1ms);
    }
  } else {
    std::this_thread::sleep_for(std::chrono::milliseconds(10 + rng() % 120));
  }
  if (test::powercut_stats().cuts == cuts_before) test::powercut_cut();
  CutResult r;
  r.acked = w->committed_seq();  // read after the cut: anything acknowledged by now must survive
  producing = false;
  producer.join();
  w.reset();  // the writer is faulted (all I/O fails); stopping it loses only unacknowledged data
  test::powercut_restore();

  // A cut before the first commit may come before the file exists at all (a loaded machine
  // starts the writer late): nothing was acknowledged, so nothing is lost.
  if (!std::filesystem::exists(db)) {
    r.integrity = r.acked == 0 ? "ok" : "database file missing after the cut";
    return r;
  }
  auto conn = Db::open(db.string(), SQLITE_OPEN_READWRITE);  // the plain unix VFS
  if (!conn) {
    r.integrity = conn.error().message;
    return r;
  }
  auto ic = check_integrity(*conn, false);
  r.integrity = ic ? *ic : ic.error().message;
  auto st = conn->prepare(
      "SELECT count(*) FROM samples WHERE sensor=(SELECT id FROM sensors WHERE name='pc') AND "
      "utc_ns > ?1 AND utc_ns <= ?2",
      false);
  if (st) {
    const std::int64_t base = kT0Ns + run * kRunSpanNs;
    st->bind(1, base);
    st->bind(2, base + static_cast<std::int64_t>(r.acked) * 1'000'000);
    if (st->step() == SQLITE_ROW) r.present = st->col_int(0);
  }
  return r;
}

TEST(StoragePowerCut, EveryAcknowledgedSampleSurvivesACut) {
  test::register_powercut_vfs();
  test::ScratchDir dir;
  std::mt19937 rng(7);
  const auto before = test::powercut_stats();
  std::uint64_t total_acked = 0;
  constexpr int kCuts = 40;
  for (int run = 0; run < kCuts; ++run) {
    const CutResult r = cut_once(dir.db(), run, rng, true);
    ASSERT_EQ(r.integrity, "ok") << "cut " << run;
    ASSERT_EQ(r.present, static_cast<std::int64_t>(r.acked)) << "cut " << run;
    total_acked += r.acked;
  }
  const auto after = test::powercut_stats();
  std::cout << "[powercut] " << kCuts << " cuts, " << total_acked << " acknowledged samples kept, "
            << (after.dropped_writes - before.dropped_writes) << " unsynced writes ("
            << (after.dropped_bytes - before.dropped_bytes) << " bytes) dropped\n";
  EXPECT_GT(total_acked, 0u);
  // The shim really cut something in flight, or the test proves nothing.
  EXPECT_GT(after.dropped_writes, before.dropped_writes);
}

// Control: with synchronous=OFF SQLite never syncs, so the same cut loses acknowledged
// commits. This shows the shim models what synchronous=FULL protects against. Seed 8 draws
// three cuts 38, 19 and 116 ms after the start; each cut's time starts at the writer's first
// acknowledged commit, or a slow start (qemu-user, docs/cross.md §4) leaves nothing to lose.
TEST(StoragePowerCut, ControlWithoutSyncLosesAcknowledgedSamples) {
  test::register_powercut_vfs();
  test::ScratchDir dir;
  std::mt19937 rng(8);
  std::int64_t lost = 0;
  std::string acked;
  for (int run = 0; run < 3; ++run) {
    const CutResult r = cut_once(dir.db(), run, rng, false, true);
    lost += static_cast<std::int64_t>(r.acked) - r.present;
    acked += " " + std::to_string(r.acked);
  }
  EXPECT_GT(lost, 0) << "acknowledged before each cut:" << acked;
}

}  // namespace
}  // namespace plumb::storage
