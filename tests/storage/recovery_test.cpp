// SPDX-License-Identifier: Apache-2.0
// Recovery (issue 17): calibrations restored from the export after a corrupt database is
// moved aside, versioned exports that never shrink, the on_open hook that lets the owner
// correct samples buffered while the calibrations were unknown, and the retry back-off.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <pwd.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <thread>

#include "plumb/storage/reader.hpp"
#include "plumb/storage/writer.hpp"
#include "powercut_vfs.hpp"
#include "test_util.hpp"

namespace plumb::storage {
namespace {

using namespace std::chrono_literals;
using test::make_sample;

WriterOptions options(const std::filesystem::path& db) {
  WriterOptions o = test::batched_options(db, "recovery-boot", 5ms);
  o.retry_interval = 20ms;
  o.retry_interval_max = 160ms;
  return o;
}

using test::wait_for;

Calibration additive(const std::string& sensor, double pitch, const std::string& by) {
  Calibration c;
  c.sensor_id = sensor;
  c.model = "additive";
  c.parameters = {{"pitch_correction_deg", pitch, 0.001}, {"roll_correction_deg", -pitch, 0.002}};
  c.provenance_json = R"({"sessions":[1,2],"source":"test"})";
  c.applied_by = by;
  c.applied_utc_ns = test::kT0Ns + static_cast<std::int64_t>(pitch * 1e9);
  return c;
}

std::filesystem::path export_of(const std::filesystem::path& db) {
  auto p = db;
  p += ".calibrations.json";
  return p;
}

std::size_t exported_calibrations(const std::filesystem::path& p) {
  std::ifstream in(p);
  auto j = nlohmann::json::parse(in, nullptr, false);
  return j.is_discarded() ? 0 : j["calibrations"].size();
}

struct Snapshot {
  std::vector<Calibration> cals;
  std::vector<CalibrationActivation> acts;
};

Snapshot snapshot(const std::filesystem::path& db, const std::vector<std::string>& sensors) {
  Snapshot s;
  auto r = Reader::open(db);
  EXPECT_TRUE(r) << r.error().message;
  if (!r) return s;
  for (const auto& id : sensors) {
    auto c = r->calibrations(id);
    auto a = r->activations(id);
    EXPECT_TRUE(c && a);
    if (c) s.cals.insert(s.cals.end(), c->begin(), c->end());
    if (a) s.acts.insert(s.acts.end(), a->begin(), a->end());
  }
  return s;
}

std::vector<StoredEvent> all_events(const std::filesystem::path& db) {
  auto r = Reader::open(db);
  if (!r) return {};
  auto ev = r->events(0, std::numeric_limits<std::int64_t>::max(), 100000);
  return ev ? *ev : std::vector<StoredEvent>{};
}

// A database with 4 calibrations of 3 sensors (one rolled back) and 3000 samples, closed.
void make_calibrated_db(const std::filesystem::path& db) {
  auto w = Writer::start(options(db));
  std::uint64_t seq = 0;
  for (int i = 0; i < 3000; ++i) seq = w->enqueue(make_sample(i % 2 ? "s1" : "s2", i));
  ASSERT_TRUE(w->wait_committed(seq, 10s));
  ASSERT_TRUE(w->add_calibration(additive("s1", 0.1, "alice"), true, "survey 1").get());
  ASSERT_TRUE(w->add_calibration(additive("s1", 0.2, "bob"), true, "survey 2").get());
  ASSERT_TRUE(w->add_calibration(additive("s2", 0.3, "alice"), true, "survey 1").get());
  ASSERT_TRUE(w->add_calibration(additive("s3", 0.4, "carol"), true, "survey 3").get());
  ASSERT_TRUE(w->rollback_calibration("s1", "dave").get());
}

void corrupt_by_truncation(const std::filesystem::path& db) {
  std::filesystem::resize_file(db, std::filesystem::file_size(db) / 2);
}

const std::vector<std::string> kSensors{"s1", "s2", "s3"};

TEST(StorageRecovery, CorruptDatabaseGetsItsCalibrationsBackFromTheExport) {
  test::ScratchDir dir;
  make_calibrated_db(dir.db());
  const Snapshot before = snapshot(dir.db(), kSensors);
  ASSERT_EQ(before.cals.size(), 4u);
  ASSERT_EQ(before.acts.size(), 5u);
  ASSERT_EQ(exported_calibrations(export_of(dir.db())), 4u);
  corrupt_by_truncation(dir.db());

  auto w = Writer::start(options(dir.db()));
  ASSERT_TRUE(w->wait_committed(w->enqueue(make_sample("s1", 9000)), 10s)) << w->stats().last_error;
  const RecoveryReport rec = w->recovery();
  ASSERT_FALSE(rec.moved_aside.empty());
  EXPECT_EQ(rec.restored_from, export_of(dir.db()));
  EXPECT_EQ(rec.calibrations_restored, 4);
  EXPECT_EQ(rec.activations_restored, 5);
  EXPECT_TRUE(rec.unrestored_sensors.empty());
  EXPECT_TRUE(rec.problem.empty()) << rec.problem;

  // Ids, sensors, parameters, provenance, who and when, and the activation history.
  const Snapshot after = snapshot(dir.db(), kSensors);
  ASSERT_EQ(after.cals.size(), before.cals.size());
  for (std::size_t i = 0; i < before.cals.size(); ++i) {
    const auto& a = before.cals[i];
    const auto& b = after.cals[i];
    EXPECT_EQ(a.id, b.id);
    EXPECT_EQ(a.sensor_id, b.sensor_id);
    EXPECT_EQ(a.model, b.model);
    ASSERT_EQ(a.parameters.size(), b.parameters.size());
    for (std::size_t k = 0; k < a.parameters.size(); ++k) {
      EXPECT_EQ(a.parameters[k].name, b.parameters[k].name);
      EXPECT_EQ(a.parameters[k].value, b.parameters[k].value);
      EXPECT_EQ(a.parameters[k].std_error, b.parameters[k].std_error);
    }
    EXPECT_EQ(nlohmann::json::parse(a.provenance_json), nlohmann::json::parse(b.provenance_json));
    EXPECT_EQ(a.applied_by, b.applied_by);
    EXPECT_EQ(a.applied_utc_ns, b.applied_utc_ns);
  }
  ASSERT_EQ(after.acts.size(), before.acts.size());
  for (std::size_t i = 0; i < before.acts.size(); ++i) {
    EXPECT_EQ(before.acts[i].id, after.acts[i].id);
    EXPECT_EQ(before.acts[i].sensor_id, after.acts[i].sensor_id);
    EXPECT_EQ(before.acts[i].calibration_id, after.acts[i].calibration_id);
    EXPECT_EQ(before.acts[i].activated_by, after.acts[i].activated_by);
    EXPECT_EQ(before.acts[i].utc_ns, after.acts[i].utc_ns);
    EXPECT_EQ(before.acts[i].reason, after.acts[i].reason);
  }
  {
    auto r = Reader::open(dir.db());
    ASSERT_TRUE(r);
    EXPECT_EQ(*r->active_calibration("s1"), 1);  // rolled back from 2 to 1 before the damage
    EXPECT_EQ(*r->active_calibration("s3"), 4);
  }
  // Said as an event (and in the log).
  ASSERT_TRUE(wait_for(
      [&] {
        for (const auto& e : all_events(dir.db())) {
          if (e.event.kind == EventKind::calibration_change &&
              e.event.detail.find("4 calibrations and 5 activations were restored") !=
                  std::string::npos)
            return true;
        }
        return false;
      },
      5s));

  // The first apply afterwards exports 5 calibrations; the 4 of before stay as the ".1".
  auto id = w->add_calibration(additive("s2", 0.5, "erin"), true, "after recovery").get();
  ASSERT_TRUE(id);
  EXPECT_EQ(*id, 5);  // ids continue after the restored ones
  EXPECT_EQ(exported_calibrations(export_of(dir.db())), 5u);
  auto first = export_of(dir.db());
  first += ".1";
  EXPECT_EQ(exported_calibrations(first), 4u);
}

TEST(StorageRecovery, WithoutAUsableExportTheLossIsReportedAndTheOldExportKept) {
  test::ScratchDir dir;
  make_calibrated_db(dir.db());
  corrupt_by_truncation(dir.db());
  // The export damaged too (all its versions): nothing can be restored.
  const auto json = export_of(dir.db());
  for (const auto& e : std::filesystem::directory_iterator(dir.path())) {
    if (e.path().filename().string().rfind(json.filename().string(), 0) == 0)
      std::filesystem::resize_file(e.path(), 40);
  }
  auto w = Writer::start(options(dir.db()));
  ASSERT_TRUE(w->wait_committed(w->enqueue(make_sample("s1", 9000)), 10s)) << w->stats().last_error;
  const RecoveryReport rec = w->recovery();
  ASSERT_FALSE(rec.moved_aside.empty());
  EXPECT_TRUE(rec.restored_from.empty());
  EXPECT_NE(rec.problem.find("no usable calibration export"), std::string::npos) << rec.problem;
  ASSERT_TRUE(wait_for(
      [&] {
        for (const auto& e : all_events(dir.db())) {
          if (e.event.kind == EventKind::storage_fault &&
              e.event.detail.find("no calibration could be restored") != std::string::npos)
            return true;
        }
        return false;
      },
      5s));
}

TEST(StorageRecovery, AnExportIsNeverReplacedByOneWithFewerCalibrations) {
  test::ScratchDir dir;
  make_calibrated_db(dir.db());
  ASSERT_EQ(exported_calibrations(export_of(dir.db())), 4u);
  // The database is lost without trace of corruption (deleted): nothing is restored, and the
  // new database's first export holds 1 calibration.
  for (const char* suffix : {"", "-wal", "-shm"}) {
    auto p = dir.db();
    p += suffix;
    std::filesystem::remove(p);
  }
  auto w = Writer::start(options(dir.db()));
  ASSERT_TRUE(w->add_calibration(additive("s1", 0.7, "frank"), true, "new").get());
  EXPECT_EQ(exported_calibrations(export_of(dir.db())), 1u);
  std::vector<std::filesystem::path> kept;
  for (const auto& e : std::filesystem::directory_iterator(dir.path())) {
    if (e.path().filename().string().find(".calibrations.json.kept-") != std::string::npos)
      kept.push_back(e.path());
  }
  ASSERT_EQ(kept.size(), 1u);
  EXPECT_EQ(exported_calibrations(kept[0]), 4u);  // the intact copy survives
  ASSERT_TRUE(wait_for(
      [&] {
        for (const auto& e : all_events(dir.db())) {
          if (e.event.kind == EventKind::storage_note &&
              e.event.detail.find("held 4 calibrations, the database only 1") != std::string::npos)
            return true;
        }
        return false;
      },
      5s));

  // Numbered predecessors are bounded: 8 more exports leave .1 ... .5 and nothing beyond.
  for (int i = 0; i < 8; ++i)
    ASSERT_TRUE(w->add_calibration(additive("s1", 1.0 + i, "frank"), true, "more").get());
  auto numbered = [&](int n) {
    auto p = export_of(dir.db());
    p += "." + std::to_string(n);
    return p;
  };
  for (int n = 1; n <= 5; ++n) EXPECT_TRUE(std::filesystem::exists(numbered(n))) << n;
  EXPECT_FALSE(std::filesystem::exists(numbered(6)));
  EXPECT_EQ(exported_calibrations(export_of(dir.db())), 9u);
  EXPECT_EQ(exported_calibrations(numbered(1)), 8u);
  EXPECT_EQ(exported_calibrations(numbered(5)), 4u);
  // A later recovery picks the export with the most calibrations.
  w.reset();
  corrupt_by_truncation(dir.db());
  auto w2 = Writer::start(options(dir.db()));
  ASSERT_TRUE(w2->wait_committed(w2->enqueue(make_sample("s1", 9000)), 10s));
  EXPECT_EQ(w2->recovery().calibrations_restored, 9);
}

// The owner's hook sees the stored active calibrations when storage finally opens, before
// the samples buffered meanwhile are committed, and corrects them: none is stored
// uncalibrated although a calibration was active.
TEST(StorageRecovery, OnOpenLetsTheOwnerCorrectSamplesBufferedWhileStorageWasLocked) {
  test::ScratchDir dir;
  {
    auto w = Writer::start(options(dir.db()));
    ASSERT_TRUE(w->add_calibration(additive("s1", 0.1, "alice"), true, "survey").get());
  }
  auto other = Db::open(dir.db().string(), SQLITE_OPEN_READWRITE);
  ASSERT_TRUE(other);
  ASSERT_TRUE(other->exec("PRAGMA locking_mode=EXCLUSIVE; BEGIN EXCLUSIVE;"));

  std::atomic<int> opened{0};
  std::vector<Calibration> seen;
  auto o = options(dir.db());
  o.on_open = [&](const std::vector<Calibration>& active) -> std::function<void(Sample&)> {
    seen = active;
    ++opened;
    if (active.empty()) return {};
    const std::int64_t id = active.front().id;
    return [id](Sample& s) {
      if (!s.corrected) s.corrected = CorrectedTilt{s.x_deg + 0.1, s.y_deg - 0.1, 0.1, 10.0, id};
    };
  };
  auto w = Writer::start(o);
  for (int i = 0; i < 200; ++i) ASSERT_NE(w->enqueue(make_sample("s1", i, 0)), 0u);
  ASSERT_TRUE(wait_for([&] { return w->stats().state == WriterState::faulted; }, 10s));
  EXPECT_EQ(opened.load(), 0);
  ASSERT_TRUE(other->exec("COMMIT"));
  other->close();
  ASSERT_TRUE(w->wait_committed(w->stats().accepted, 10s)) << w->stats().last_error;
  EXPECT_EQ(opened.load(), 1);
  ASSERT_EQ(seen.size(), 1u);
  EXPECT_EQ(seen[0].sensor_id, "s1");
  EXPECT_EQ(seen[0].id, 1);
  EXPECT_EQ(seen[0].parameters.size(), 2u);
  auto r = Reader::open(dir.db());
  ASSERT_TRUE(r);
  auto stored = r->samples("s1", 0, std::numeric_limits<std::int64_t>::max());
  ASSERT_TRUE(stored);
  ASSERT_EQ(stored->size(), 200u);
  for (const auto& s : *stored) {
    ASSERT_TRUE(s.sample.corrected) << s.sample.time.utc_ns;
    EXPECT_EQ(s.sample.corrected->calibration_id, 1);
  }
}

TEST(StorageRecovery, RetryBackoffDoublesUpToItsBoundAndResets) {
  RetryBackoff b(100ms, 1000ms);
  std::vector<std::chrono::milliseconds> got;
  for (int i = 0; i < 7; ++i) got.push_back(b.next());
  EXPECT_EQ(got, (std::vector<std::chrono::milliseconds>{100ms, 200ms, 400ms, 800ms, 1000ms, 1000ms,
                                                         1000ms}));
  b.reset();
  EXPECT_EQ(b.next(), 100ms);
  RetryBackoff tight(500ms, 100ms);  // a bound below the start is the start
  EXPECT_EQ(tight.next(), 500ms);
  EXPECT_EQ(tight.next(), 500ms);
}

// The writer's own schedule while a fault lasts (observed through on_retry_wait, so the
// test checks the delays asked for, not how long the machine took), and after recovery
// the back-off starts again from retry_interval.
TEST(StorageRecovery, WriterRetriesWithBoundedExponentialBackoff) {
  test::register_powercut_vfs();
  test::ScratchDir dir;
  std::mutex m;
  std::vector<std::chrono::milliseconds> delays;
  auto o = options(dir.db());
  o.vfs = test::kPowercutVfs;
  o.retry_interval = 1ms;
  o.retry_interval_max = 8ms;
  o.on_retry_wait = [&](std::chrono::milliseconds d) {
    std::lock_guard lk(m);
    delays.push_back(d);
  };
  const auto count = [&] {
    std::lock_guard lk(m);
    return delays.size();
  };
  auto w = Writer::start(o);
  ASSERT_TRUE(w->wait_committed(w->enqueue(make_sample("s1", 0)), 5s));
  for (int round = 0; round < 2; ++round) {
    test::powercut_fail_writes(SQLITE_IOERR_WRITE);
    w->enqueue(make_sample("s1", 1 + round));
    ASSERT_TRUE(wait_for([&] { return count() >= 6; }, 30s));
    test::powercut_fail_writes(0);
    ASSERT_TRUE(w->wait_committed(w->stats().accepted, 20s)) << w->stats().last_error;
    std::lock_guard lk(m);
    const std::vector<std::chrono::milliseconds> head(delays.begin(), delays.begin() + 6);
    // Round 2 shows that a success resets the back-off to retry_interval.
    EXPECT_EQ(head, (std::vector<std::chrono::milliseconds>{1ms, 2ms, 4ms, 8ms, 8ms, 8ms}))
        << "round " << round;
    delays.clear();
  }
}

// Issue 17 item 4 as reproduced: a non-root writer and `chmod 444 plumb.db` (SQLite then
// creates -wal and -shm 0444 too), fixed later with `chmod 644` on all three while a reader
// connection of the same process stays open. The writer must pick the fixed file up at a
// retry (reopening its connection) and commit what it buffered, without a restart. As root,
// the writer thread runs as nobody (root ignores file modes); credentials are per thread at
// the system-call level, and the writer thread inherits them from the thread that starts it.
//
// Which way SQLite's per-process wal-index (-shm) node goes depends on who opens it first:
// the first connection that finds a -shm it cannot write maps it read-only, and every later
// connection of the process joins that node until the last one closes. A -shm the first
// connection creates is writable. The writer's failed connections come and go between
// retries, so the test parks the writer in its retry wait (it holds no connection there)
// and makes sure that the reader is the first, on a 0444 -shm: the case the reproduction
// found, made deterministic. (Left to chance, CI once saw the writer recover while the
// reader was open, 41 ms into the fault.)
TEST(StorageRecovery, ReadOnlyFileFixedByChmodIsPickedUpOnceReadersOfTheFaultAreClosed) {
  test::ScratchDir dir;
  const bool as_root = ::geteuid() == 0;
  if (as_root && (::chmod(dir.path().c_str(), 0777) != 0 || ::getpwnam("nobody") == nullptr)) {
    GTEST_SKIP() << "no user nobody to run the writer as (root ignores file modes)";
  }
  const passwd* nobody = as_root ? ::getpwnam("nobody") : nullptr;
  const auto become_nobody = [&] {
    return !as_root ||
           (::syscall(SYS_setresgid, nobody->pw_gid, nobody->pw_gid, nobody->pw_gid) == 0 &&
            ::syscall(SYS_setresuid, nobody->pw_uid, nobody->pw_uid, nobody->pw_uid) == 0);
  };
  // The writer's retry wait, holdable: while `hold` is set the writer parks in it.
  struct Gate {
    std::mutex m;
    std::condition_variable cv;
    bool hold = false;
    bool parked = false;
    int retries = 0;
  };
  auto gate = std::make_shared<Gate>();
  const auto retries = [&] {
    std::lock_guard lk(gate->m);
    return gate->retries;
  };
  std::unique_ptr<Writer> w;
  auto with_gate = options(dir.db());
  with_gate.on_retry_wait = [gate](std::chrono::milliseconds) {
    std::unique_lock lk(gate->m);
    ++gate->retries;
    gate->parked = true;
    gate->cv.notify_all();
    gate->cv.wait(lk, [&] { return !gate->hold; });
    gate->parked = false;
  };
  bool dropped = true;
  std::thread starter([&] {
    dropped = become_nobody();
    if (!dropped) return;
    {
      auto first = Writer::start(options(dir.db()));
      ASSERT_TRUE(first->wait_committed(first->enqueue(make_sample("s1", 0)), 10s));
    }
    ASSERT_EQ(::chmod(dir.db().c_str(), 0444), 0);
    w = Writer::start(with_gate);
  });
  starter.join();
  if (!dropped) GTEST_SKIP() << "cannot switch a thread to user nobody";
  ASSERT_TRUE(w);
  for (int i = 1; i <= 130; ++i) ASSERT_NE(w->enqueue(make_sample("s1", i)), 0u);
  ASSERT_TRUE(wait_for([&] { return w->stats().state == WriterState::faulted; }, 10s));
  EXPECT_NE(w->stats().last_error.find("readonly"), std::string::npos) << w->stats().last_error;
  {
    std::unique_lock lk(gate->m);
    gate->hold = true;
    ASSERT_TRUE(gate->cv.wait_for(lk, 10s, [&] { return gate->parked; }));
  }
  // The writer holds no connection now. A -shm that SQLite left behind is 0444 already; one
  // it removed is made so, as the reproduction's was.
  auto shm = dir.db();
  shm += "-shm";
  std::optional<Reader> reader;
  std::thread opener([&] {
    if (!become_nobody()) return;
    if (!std::filesystem::exists(shm)) {
      const int fd = ::open(shm.c_str(), O_CREAT | O_EXCL | O_WRONLY | O_CLOEXEC, 0444);
      if (fd < 0) return;
      ::close(fd);
    }
    if (::chmod(shm.c_str(), 0444) != 0) return;
    // A reader of the same process and user, held open, as the socket's workers hold theirs.
    if (auto r = Reader::open(dir.db())) {
      if (r->latest("s1")) reader.emplace(std::move(*r));
    }
  });
  opener.join();
  ASSERT_TRUE(reader);
  EXPECT_EQ(w->committed_seq(), 0u);
  for (const char* suffix : {"", "-wal", "-shm"}) {
    auto p = dir.db();
    p += suffix;
    if (std::filesystem::exists(p)) {
      ASSERT_EQ(::chmod(p.c_str(), 0644), 0) << p;
    }
  }
  const auto before = retries();
  {
    std::lock_guard lk(gate->m);
    gate->hold = false;
  }
  gate->cv.notify_all();
  // While that reader stays open, the process's -shm node stays read-only, and every reopen
  // of the writer joins it: still faulted after 5 more retries.
  ASSERT_TRUE(wait_for([&] { return retries() >= before + 5; }, 20s));
  EXPECT_EQ(w->stats().state, WriterState::faulted);
  EXPECT_EQ(w->committed_seq(), 0u);
  // plumbd's socket workers therefore close a reader after each request while the -shm is
  // not writable (request_worker.cpp); once it is closed, the next reopen commits within the
  // back-off bound (160 ms here): a generous bound.
  reader.reset();
  ASSERT_TRUE(w->wait_committed(w->stats().accepted, 20s)) << w->stats().last_error;
  EXPECT_EQ(w->stats().state, WriterState::healthy);
  auto check = Reader::open(dir.db());
  ASSERT_TRUE(check);
  auto n = check->samples("s1", 0, std::numeric_limits<std::int64_t>::max());
  ASSERT_TRUE(n);
  EXPECT_EQ(n->size(), 131u);
}

}  // namespace
}  // namespace plumb::storage
