// SPDX-License-Identifier: Apache-2.0
// Crash test: a child writes continuously and is SIGKILLed at random moments; after each
// kill the database opens, passes integrity_check and holds every acknowledged sample.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <iostream>
#include <random>
#include <thread>

#include "plumb/storage/schema.hpp"
#include "plumb/storage/sqlite.hpp"
#include "plumb/storage/writer.hpp"
#include "rollup_check.hpp"
#include "test_util.hpp"

namespace plumb::storage {
namespace {

constexpr std::int64_t kBase = 1'765'000'000'000'000'000;
constexpr int kKills = 200;
constexpr int kKillsPerDatabase = 25;

struct Child {
  pid_t pid = -1;
  int out = -1;  // read end of the child's fd 3
};

Child spawn(const std::filesystem::path& db, int run) {
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) return {};
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::dup2(fds[1], 3);  // acknowledgements; stdout and stderr go to /dev/null
    const int devnull = ::open("/dev/null", O_WRONLY);
    if (devnull >= 0) {
      ::dup2(devnull, 1);
      ::dup2(devnull, 2);
    }
    const std::string db_s = db.string();
    const std::string run_s = std::to_string(run);
    char* const argv[] = {const_cast<char*>(PLUMB_STORAGE_CRASH_CHILD),
                          const_cast<char*>(db_s.c_str()), const_cast<char*>(run_s.c_str()),
                          nullptr};
    ::execv(PLUMB_STORAGE_CRASH_CHILD, argv);
    ::_exit(127);
  }
  ::close(fds[1]);
  return {pid, fds[0]};
}

// Reads acknowledgements until EOF (the child is dead) or, with a timeout, until the first.
std::uint64_t read_acks(int fd, std::uint64_t acked, int timeout_ms, bool until_eof) {
  std::uint64_t buf[512];
  std::size_t partial = 0;
  auto* bytes = reinterpret_cast<unsigned char*>(buf);
  while (true) {
    pollfd p{fd, POLLIN, 0};
    const int pr = ::poll(&p, 1, until_eof ? -1 : timeout_ms);
    if (pr <= 0) return acked;
    const ssize_t n = ::read(fd, bytes + partial, sizeof buf - partial);
    if (n <= 0) return acked;
    partial += static_cast<std::size_t>(n);
    const std::size_t whole = partial / 8;
    if (whole > 0) acked = std::max(acked, buf[whole - 1]);
    const std::size_t rest = partial % 8;
    std::memmove(bytes, bytes + whole * 8, rest);
    partial = rest;
    if (!until_eof && acked > 0) return acked;
  }
}

TEST(StorageCrash, SigkillAtRandomMomentsLosesNoAcknowledgedSample) {
  test::ScratchDir dir;
  std::mt19937 rng(20261212);
  int kills_after_ack = 0;
  std::uint64_t total_acked = 0;
  std::vector<std::uint64_t> acked_by_run(kKills, 0);
  for (int run = 0; run < kKills; ++run) {
    const auto db = dir.path() / ("crash-" + std::to_string(run / kKillsPerDatabase) + ".db");
    Child c = spawn(db, run);
    ASSERT_GT(c.pid, 0);
    std::uint64_t acked = 0;
    if (rng() % 4 == 0) {
      // Early kill: during open, quick_check, migration or the first batches.
      std::this_thread::sleep_for(std::chrono::microseconds(rng() % 20000));
    } else {
      acked = read_acks(c.out, 0, 5000, false);
      std::this_thread::sleep_for(std::chrono::microseconds(rng() % 30000));
    }
    ::kill(c.pid, SIGKILL);
    acked = read_acks(c.out, acked, 0, true);
    int status = 0;
    ::waitpid(c.pid, &status, 0);
    ::close(c.out);
    ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL)
        << "child ended by itself, status " << status;
    if (acked > 0) ++kills_after_ack;
    acked_by_run[static_cast<std::size_t>(run)] = acked;
    total_acked += acked;

    auto conn = Db::open(db.string(), SQLITE_OPEN_READWRITE);
    ASSERT_TRUE(conn) << conn.error().message;
    auto ic = check_integrity(*conn, /*quick=*/false);
    ASSERT_TRUE(ic) << ic.error().message;
    ASSERT_EQ(*ic, "ok") << "run " << run;
    if (acked == 0) continue;
    // Every run of this database so far: all acknowledged samples present, none missing.
    for (int r = run - run % kKillsPerDatabase; r <= run; ++r) {
      const std::uint64_t want = acked_by_run[static_cast<std::size_t>(r)];
      if (want == 0) continue;
      auto st = conn->prepare(
          "SELECT count(*) FROM samples WHERE sensor=(SELECT id FROM sensors WHERE name='crash') "
          "AND utc_ns > ?1 AND utc_ns <= ?2",
          false);
      ASSERT_TRUE(st);
      const std::int64_t base = kBase + static_cast<std::int64_t>(r) * 1'000'000'000'000;
      st->bind(1, base);
      st->bind(2, base + static_cast<std::int64_t>(want) * 1'000'000);
      ASSERT_EQ(st->step(), SQLITE_ROW);
      ASSERT_EQ(static_cast<std::uint64_t>(st->col_int(0)), want)
          << "run " << r << " after kill " << run;
    }
  }
  RecordProperty("kills", kKills);
  RecordProperty("kills_after_ack", kills_after_ack);
  RecordProperty("acked_samples", static_cast<int>(total_acked));
  std::cout << "[crash] " << kKills << " SIGKILLs, " << kills_after_ack
            << " after at least one acknowledgement, " << total_acked
            << " acknowledged samples verified\n";
  EXPECT_GE(kills_after_ack, kKills / 2);
  // The children never flushed their rollups (every ~10 min): the samples committed after
  // the last flush are taken back into the rollups when a writer opens the file, so after
  // an orderly stop the rollups equal a recomputation from the stored samples.
  for (int d = 0; d * kKillsPerDatabase < kKills; ++d) {
    const auto db = dir.path() / ("crash-" + std::to_string(d) + ".db");
    {
      WriterOptions o;
      o.db_path = db;
      o.boot_id = "crash-boot";
      o.export_calibrations_json = false;
      o.retention.raw_keep_s = 0;
      auto w = Writer::start(o);
      w->stop();
    }
    auto r = Reader::open(db);
    ASSERT_TRUE(r) << r.error().message;
    test::expect_rollups_match_raw(*r, "crash");
  }
}

}  // namespace
}  // namespace plumb::storage
