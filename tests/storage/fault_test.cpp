// SPDX-License-Identifier: Apache-2.0
// Storage faults: corrupt or locked file at start, disk full, read-only; buffering and resume.
#include <gtest/gtest.h>
#include <sched.h>
#include <sys/mount.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <iostream>
#include <thread>

#include "plumb/storage/reader.hpp"
#include "plumb/storage/schema.hpp"
#include "plumb/storage/writer.hpp"
#include "powercut_vfs.hpp"
#include "test_util.hpp"

namespace plumb::storage {
namespace {

using namespace std::chrono_literals;
using namespace test;  // tests/storage/test_util.hpp

WriterOptions options(const std::filesystem::path& db) {
  WriterOptions o = test::batched_options(db, "fault-boot", 5ms);
  o.retry_interval = 20ms;
  return o;
}

std::int64_t count_events(const std::filesystem::path& db, EventKind kind) {
  auto r = Reader::open(db);
  if (!r) return -1;
  auto ev = r->events(0, std::numeric_limits<std::int64_t>::max(), 100000);
  return std::count_if(ev->begin(), ev->end(),
                       [&](const StoredEvent& e) { return e.event.kind == kind; });
}

std::int64_t count_samples(const std::filesystem::path& db, const std::string& sensor) {
  auto r = Reader::open(db);
  if (!r) return -1;
  return static_cast<std::int64_t>(
      r->samples(sensor, 0, std::numeric_limits<std::int64_t>::max())->size());
}

// After a fault clears, every sample accepted by enqueue() is committed and the fault and
// the resumption are both in the event log.
void expect_resumed(Writer& w, const std::filesystem::path& db, const std::string& sensor,
                    std::int64_t stored_before = 0) {
  const auto accepted = w.stats().accepted;
  ASSERT_TRUE(w.wait_committed(accepted, 10s)) << w.stats().last_error;
  EXPECT_EQ(w.stats().state, WriterState::healthy);
  EXPECT_EQ(w.stats().overflowed, 0u);
  w.flush();
  ASSERT_TRUE(wait_for([&] { return count_events(db, EventKind::storage_resumed) >= 1; }, 5s));
  EXPECT_GE(count_events(db, EventKind::storage_fault), 1);
  EXPECT_EQ(count_samples(db, sensor), stored_before + static_cast<std::int64_t>(accepted));
}

TEST(StorageFaults, GarbageFileIsMovedAsideAndANewDatabaseStarted) {
  test::ScratchDir dir;
  { std::ofstream(dir.db()) << std::string(10000, 'x'); }
  auto w = Writer::start(options(dir.db()));
  const auto seq = w->enqueue(make_sample("s1", 0));
  ASSERT_TRUE(w->wait_committed(seq, 5s)) << w->stats().last_error;
  int aside = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir.path())) {
    if (e.path().filename().string().find("plumb.db.corrupt-") == 0) {
      ++aside;
      EXPECT_EQ(std::filesystem::file_size(e.path()), 10000u);  // kept byte for byte
    }
  }
  EXPECT_EQ(aside, 1);
  w->flush();
  // One fault for the move, one for the calibrations that could not be restored (no export).
  EXPECT_TRUE(wait_for([&] { return count_events(dir.db(), EventKind::storage_fault) == 2; }, 5s));
}

TEST(StorageFaults, DamagedPageFailsQuickCheckAndIsMovedAside) {
  test::ScratchDir dir;
  {
    auto w = Writer::start(options(dir.db()));
    std::uint64_t seq = 0;
    for (int i = 0; i < 3000; ++i) seq = w->enqueue(make_sample("s1", i));
    ASSERT_TRUE(w->wait_committed(seq, 10s));
  }
  {
    // Overwrite the middle of the file (b-tree pages) with noise.
    std::fstream f(dir.db(), std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(static_cast<std::streamoff>(std::filesystem::file_size(dir.db()) / 2));
    const std::string noise(8192, '\x5a');
    f.write(noise.data(), static_cast<std::streamsize>(noise.size()));
  }
  auto w = Writer::start(options(dir.db()));
  const auto seq = w->enqueue(make_sample("s1", 5000));
  ASSERT_TRUE(w->wait_committed(seq, 5s)) << w->stats().last_error;
  EXPECT_EQ(count_samples(dir.db(), "s1"), 1);
  bool aside = false;
  for (const auto& e : std::filesystem::directory_iterator(dir.path())) {
    aside |= e.path().filename().string().find("plumb.db.corrupt-") == 0;
  }
  EXPECT_TRUE(aside);
}

TEST(StorageFaults, LockedDatabaseAtStartIsRetriedWhileSamplesWaitInMemory) {
  test::ScratchDir dir;
  {
    auto w = Writer::start(options(dir.db()));
    w->wait_committed(w->enqueue(make_sample("s1", 0)), 5s);
  }
  // Another process-like connection takes the write lock and holds it.
  auto other = Db::open(dir.db().string(), SQLITE_OPEN_READWRITE);
  ASSERT_TRUE(other);
  ASSERT_TRUE(other->exec("PRAGMA locking_mode=EXCLUSIVE; BEGIN EXCLUSIVE;"));
  auto o = options(dir.db());
  auto w = Writer::start(o);
  for (int i = 1; i <= 300; ++i) ASSERT_NE(w->enqueue(make_sample("s1", i)), 0u);  // never blocks
  ASSERT_TRUE(wait_for([&] { return w->stats().state == WriterState::faulted; }, 10s));
  EXPECT_EQ(w->committed_seq(), 0u);
  ASSERT_TRUE(other->exec("COMMIT"));
  other->close();
  expect_resumed(*w, dir.db(), "s1", 1);
}

TEST(StorageFaults, DiskFullViaMaxPageCountBuffersThenResumes) {
  test::ScratchDir dir;
  auto o = options(dir.db());
  o.max_page_count = 40;  // 160 KiB at 4 KiB pages
  auto w = Writer::start(o);
  int i = 0;
  while (w->stats().state != WriterState::faulted && i < 200000) {
    w->enqueue(make_sample("s1", i++));
    if (i % 100 == 0) std::this_thread::sleep_for(1ms);
  }
  ASSERT_TRUE(wait_for([&] { return w->stats().state == WriterState::faulted; }, 10s));
  EXPECT_NE(w->stats().last_error.find("full"), std::string::npos) << w->stats().last_error;
  for (int k = 0; k < 500; ++k) ASSERT_NE(w->enqueue(make_sample("s1", i++)), 0u);
  EXPECT_LT(w->committed_seq(), w->stats().accepted);
  w->set_max_page_count(0);  // space again (a configuration reload or freed pages)
  expect_resumed(*w, dir.db(), "s1");
}

TEST(StorageFaults, OverflowIsCountedWhenTheBufferIsFull) {
  test::ScratchDir dir;
  auto o = options(dir.db());
  o.max_page_count = 30;
  o.buffer_capacity = 1000;
  auto w = Writer::start(o);
  int i = 0;
  while (w->stats().state != WriterState::faulted && i < 200000) {
    w->enqueue(make_sample("s1", i++));
    if (i % 100 == 0) std::this_thread::sleep_for(1ms);
  }
  ASSERT_EQ(w->stats().state, WriterState::faulted);
  for (int k = 0; k < 2000; ++k) w->enqueue(make_sample("s1", i++));
  const auto s = w->stats();
  EXPECT_GT(s.overflowed, 0u);
  EXPECT_LE(s.buffered, 1000u);
  EXPECT_EQ(s.accepted + s.overflowed, static_cast<std::uint64_t>(i));
}

TEST(StorageFaults, WriteErrorsMidRunViaShimBufferThenResume) {
  test::register_powercut_vfs();
  for (int code : {SQLITE_FULL, SQLITE_IOERR_WRITE}) {  // disk full; EROFS after a remount
    test::ScratchDir dir;
    auto o = options(dir.db());
    o.vfs = test::kPowercutVfs;
    auto w = Writer::start(o);
    ASSERT_TRUE(w->wait_committed(w->enqueue(make_sample("s1", 0)), 5s));
    test::powercut_fail_writes(code);
    for (int i = 1; i < 400; ++i) w->enqueue(make_sample("s1", i));
    ASSERT_TRUE(wait_for([&] { return w->stats().state == WriterState::faulted; }, 10s)) << code;
    test::powercut_fail_writes(0);
    expect_resumed(*w, dir.db(), "s1");
  }
}

// A real small file system: a tmpfs mounted in a private mount namespace (unshare -m).
class StorageTmpfs : public ::testing::Test {
 protected:
  [[nodiscard]] virtual const char* size() const { return "size=1m"; }
  void SetUp() override {
    if (::unshare(CLONE_NEWNS) != 0) {
      GTEST_SKIP() << "unshare(CLONE_NEWNS) failed (" << std::strerror(errno)
                   << "): needs CAP_SYS_ADMIN; the max_page_count and shim tests cover this";
    }
    if (::mount(nullptr, "/", nullptr, MS_REC | MS_PRIVATE, nullptr) != 0) {
      GTEST_SKIP() << "cannot make mounts private: " << std::strerror(errno);
    }
    mnt_ = dir_.path() / "mnt";
    std::filesystem::create_directory(mnt_);
    if (::mount("tmpfs", mnt_.c_str(), "tmpfs", 0, size()) != 0) {
      GTEST_SKIP() << "mount tmpfs failed: " << std::strerror(errno);
    }
    mounted_ = true;
  }
  void TearDown() override {
    if (mounted_) ::umount2(mnt_.c_str(), MNT_DETACH);
  }
  bool remount(bool read_only) {
    return ::mount("tmpfs", mnt_.c_str(), "tmpfs", MS_REMOUNT | (read_only ? MS_RDONLY : 0),
                   size()) == 0;
  }
  test::ScratchDir dir_;
  std::filesystem::path mnt_;
  bool mounted_ = false;
};

TEST_F(StorageTmpfs, DiskFullOnTmpfsBuffersAndResumesWhenSpaceIsFreed) {
  const auto ballast = mnt_ / "ballast";
  { std::ofstream(ballast) << std::string(600 * 1024, 'b'); }
  const auto db = mnt_ / "plumb.db";
  auto o = options(db);
  o.retention.volume_reserve_bytes = 0;  // no pruning at the reserve: the fault path itself
  auto w = Writer::start(o);
  int i = 0;
  // Stop producing at the first fault: near full the writer may flap between faulted and
  // resumed (a checkpoint frees WAL space), and this test frees a known amount of space.
  while (w->stats().faults == 0 && i < 300000) {
    w->enqueue(make_sample("s1", i++));
    if (i % 100 == 0) std::this_thread::sleep_for(1ms);
  }
  ASSERT_GE(w->stats().faults, 1u);
  EXPECT_NE(w->stats().last_error.find("full"), std::string::npos) << w->stats().last_error;
  for (int k = 0; k < 200; ++k) ASSERT_NE(w->enqueue(make_sample("s1", i++)), 0u);
  std::filesystem::remove(ballast);
  expect_resumed(*w, db, "s1");
}

TEST_F(StorageTmpfs, ReadOnlyFileSystemAtStartBuffersAndResumesWhenWritable) {
  const auto db = mnt_ / "plumb.db";
  {
    auto w = Writer::start(options(db));
    w->wait_committed(w->enqueue(make_sample("s1", 0)), 5s);
  }
  ASSERT_TRUE(remount(true)) << std::strerror(errno);
  auto w = Writer::start(options(db));
  for (int i = 1; i <= 300; ++i) ASSERT_NE(w->enqueue(make_sample("s1", i)), 0u);
  ASSERT_TRUE(wait_for([&] { return w->stats().state == WriterState::faulted; }, 10s));
  EXPECT_EQ(w->committed_seq(), 0u);
  ASSERT_TRUE(remount(false)) << std::strerror(errno);
  const auto accepted = w->stats().accepted;
  ASSERT_TRUE(w->wait_committed(accepted, 10s)) << w->stats().last_error;
  w->flush();
  ASSERT_TRUE(wait_for([&] { return count_events(db, EventKind::storage_resumed) >= 1; }, 5s));
  EXPECT_EQ(count_samples(db, "s1"), 301);
}

// Issue 17 item 1: a 2 MiB tmpfs as the state directory. Before the WAL budget the WAL grew
// to SQLite's default of 1000 pages (4 MiB) and filled the volume; its checkpoint needed the
// database file to grow and had no room, so the writer stayed faulted for good.
class StorageSmallVolume : public StorageTmpfs {
 protected:
  [[nodiscard]] const char* size() const override { return "size=2m"; }
};

std::int64_t bytes_of(const std::filesystem::path& p) {
  std::error_code ec;
  const auto n = std::filesystem::file_size(p, ec);
  return ec ? 0 : static_cast<std::int64_t>(n);
}

// Fed 800 samples per commit as fast as the writer takes them (100 times the daemon's rate
// of 8 samples/s), about 3 MB of rows into 2 MiB: the oldest raw samples must be pruned
// before the volume fills, the WAL must stay within its budget, every enqueued sample must
// be committed (stored or, oldest first, pruned: none lost), and a restart on the nearly
// full volume keeps everything committed. Before pruning was driven by the deficit (one
// sensor's oldest rows per retention interval freed hardly a page of the time-clustered
// table) it ended in "disk full" at chunk 40 (database 1.86 MB, WAL 200 KB).
TEST_F(StorageSmallVolume, WalStaysWithinBudgetOldestSamplesArePrunedAndARestartKeepsAll) {
  const auto db = mnt_ / "plumb.db";
  auto wal = db;
  wal += "-wal";
  auto o = options(db);
  o.batch_max_items = 400;
  o.retention.prune_interval = 50ms;
  o.retention.prune_rows_per_step = 4000;
  const std::vector<std::string> sensors{"a", "b", "c", "d", "e", "f", "g", "h"};
  std::int64_t i = 0;
  std::int64_t max_wal = 0;
  std::uint64_t pruned = 0;
  {
    auto w = Writer::start(o);
    // 8 sensors x 8,000 samples: about 3 MB of rows, more than the volume holds.
    for (int chunk = 0; chunk < 80; ++chunk) {
      std::uint64_t seq = 0;
      for (int k = 0; k < 100; ++k, ++i) {
        for (const auto& s : sensors) seq = w->enqueue(make_sample(s, i));
      }
      ASSERT_TRUE(w->wait_committed(seq, 20s))
          << "chunk " << chunk << ": " << w->stats().last_error << " (db " << bytes_of(db)
          << " B, wal " << bytes_of(wal) << " B)";
      max_wal = std::max(max_wal, bytes_of(wal));
    }
    EXPECT_GT(w->stats().pruned_rows, 0u);
    EXPECT_GT(w->stats().wal_budget_bytes, 0);
    EXPECT_LE(max_wal, 2 * 1024 * 1024 / 16 + 64 * 1024) << "WAL past its budget";
    // Stopped before its tally is read: the writer's last pass on the way out may still
    // prune for the volume (under ASan it did: 616 rows missing from a tally read early).
    w->stop();
    std::cout << "[small volume] db " << bytes_of(db) << " B, max wal " << max_wal
              << " B, wal budget " << w->stats().wal_budget_bytes << " B, pruned "
              << w->stats().pruned_rows << " rows, faults " << w->stats().faults << "\n";
    pruned = w->stats().pruned_rows;
    EXPECT_EQ(w->stats().accepted, static_cast<std::uint64_t>(i) * sensors.size());
  }
  // A restart on the nearly full volume keeps every committed sample: the newest of each
  // sensor is there, and writing goes on.
  auto w = Writer::start(o);
  std::uint64_t seq = 0;
  for (const auto& s : sensors) seq = w->enqueue(make_sample(s, i));
  ASSERT_TRUE(w->wait_committed(seq, 20s)) << w->stats().last_error;
  auto r = Reader::open(db);
  ASSERT_TRUE(r);
  for (const auto& s : sensors) {
    auto latest = r->latest(s);
    ASSERT_TRUE(latest && latest->has_value()) << s;
    EXPECT_EQ((*latest)->sample.time.utc_ns, make_sample(s, i).time.utc_ns) << s;
    auto before = r->samples(s, make_sample(s, i - 500).time.utc_ns, make_sample(s, i).time.utc_ns);
    ASSERT_TRUE(before);
    EXPECT_EQ(before->size(), 500u) << s << ": the newest committed samples were kept";
  }
  // Nothing lost: every sample enqueued is in the file or was pruned (oldest first). The
  // writer is stopped first: it may still prune, and the count must match its tally.
  w->stop();
  pruned += w->stats().pruned_rows;
  std::int64_t stored = 0;
  for (const auto& s : sensors) stored += count_samples(db, s);
  const auto enqueued = static_cast<std::int64_t>((i + 1) * std::ssize(sensors));
  std::cout << "[small volume] restart: " << stored << " samples stored, " << pruned << " pruned, "
            << enqueued - stored - static_cast<std::int64_t>(pruned) << " lost\n";
  EXPECT_EQ(stored + static_cast<std::int64_t>(pruned), enqueued) << "samples lost";
}

}  // namespace
}  // namespace plumb::storage

namespace plumb::storage {
namespace {

// While writing is faulted, the fault event and events enqueued meanwhile are not in the
// database, yet unstored_events() shows them, in order (plumbctl events serves them as
// "stored": false; issue 17). Once writing resumes they are stored and leave the memo.
TEST(StorageFaults, UnstoredEventsAreShownUntilWritingResumes) {
  test::ScratchDir dir;
  auto o = options(dir.db());
  o.max_page_count = 40;
  auto w = Writer::start(o);
  Event first;
  first.time = plumb::now();
  first.kind = EventKind::reload;
  first.detail = "before the fault";
  ASSERT_TRUE(w->enqueue(first));
  ASSERT_TRUE(wait_for([&] { return w->unstored_events().empty(); }, 10s));
  int i = 0;
  while (w->stats().state != WriterState::faulted && i < 200000) {
    w->enqueue(make_sample("s1", i++));
    if (i % 100 == 0) std::this_thread::sleep_for(1ms);
  }
  ASSERT_TRUE(wait_for([&] { return w->stats().state == WriterState::faulted; }, 10s));
  // The state is set just before the fault event is noted.
  ASSERT_TRUE(wait_for([&] { return !w->unstored_events().empty(); }, 10s));
  Event during;
  during.time = plumb::now();
  during.kind = EventKind::clock_step;
  during.detail = "during the fault";
  ASSERT_TRUE(w->enqueue(during));
  const auto shown = w->unstored_events();
  ASSERT_EQ(shown.size(), 2u);
  EXPECT_EQ(shown[0].kind, EventKind::storage_fault);
  EXPECT_EQ(shown[1].detail, "during the fault");
  EXPECT_EQ(count_events(dir.db(), EventKind::storage_fault), 0);

  w->set_max_page_count(0);
  ASSERT_TRUE(wait_for([&] { return w->unstored_events().empty(); }, 10s))
      << w->unstored_events().size() << " still unstored";
  EXPECT_EQ(count_events(dir.db(), EventKind::storage_fault), 1);
  EXPECT_EQ(count_events(dir.db(), EventKind::clock_step), 1);
  w->stop();
}

}  // namespace
}  // namespace plumb::storage
