// SPDX-License-Identifier: Apache-2.0
// Tests of plumbd's log sink: journald priority prefixes and repeat suppression.
#include "plumb/daemon/logging.hpp"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <spdlog/spdlog.h>
#include <stdlib.h>
#include <sys/stat.h>
#include <unistd.h>

#include <string>

namespace {

// Makes fd "the journal's stream" as systemd does: JOURNAL_STREAM=DEV:INODE of fd.
void pretend_journal(int fd) {
  struct stat st {};
  ASSERT_EQ(fstat(fd, &st), 0);
  const std::string v = std::to_string(static_cast<unsigned long long>(st.st_dev)) + ":" +
                        std::to_string(static_cast<unsigned long long>(st.st_ino));
  ASSERT_EQ(setenv("JOURNAL_STREAM", v.c_str(), 1), 0);
}

std::string drain(int fd) {
  std::string out;
  char buf[4096];
  ssize_t n;
  while ((n = read(fd, buf, sizeof(buf))) > 0) out.append(buf, static_cast<std::size_t>(n));
  return out;
}

TEST(Logging, JournalPrefixesAndRepeatSuppression) {
  int p[2];
  ASSERT_EQ(pipe2(p, O_NONBLOCK), 0);
  pretend_journal(p[1]);
  plumb::daemon::setup_logging({"debug", 3600, p[1]});
  spdlog::error("sensor L1 timeout after 201 ms");
  spdlog::warn("bus0 slow");
  spdlog::info("started");
  spdlog::debug("detail");
  for (int i = 0; i < 50; ++i) spdlog::error("sensor L1 timeout after {} ms", 200 + i);
  spdlog::error("sensor L2 timeout after 201 ms");  // different text: not suppressed
  const std::string out = drain(p[0]);
  EXPECT_EQ(out,
            "<3>plumbd: error: sensor L1 timeout after 201 ms\n"
            "<4>plumbd: warning: bus0 slow\n"
            "<6>plumbd: info: started\n"
            "<7>plumbd: debug: detail\n"
            "<3>plumbd: error: sensor L2 timeout after 201 ms\n");
  close(p[0]);
  close(p[1]);
}

TEST(Logging, SuppressedCountIsReportedWhenTheWindowEnds) {
  int p[2];
  ASSERT_EQ(pipe2(p, O_NONBLOCK), 0);
  pretend_journal(p[1]);
  plumb::daemon::setup_logging({"info", 1, p[1]});
  for (int i = 0; i < 5; ++i) spdlog::warn("port /dev/ttyUSB0 unavailable");
  usleep(1'100'000);  // real time is the point: the 1 s window runs on the sink's steady clock
  spdlog::warn("port /dev/ttyUSB0 unavailable");
  EXPECT_EQ(drain(p[0]),
            "<4>plumbd: warning: port /dev/ttyUSB0 unavailable\n"
            "<4>plumbd: warning: [4 similar messages suppressed] port /dev/ttyUSB0 unavailable\n");
  close(p[0]);
  close(p[1]);
}

TEST(Logging, LevelFiltersAndNoLimitWhenWindowIsZero) {
  int p[2];
  ASSERT_EQ(pipe2(p, O_NONBLOCK), 0);
  pretend_journal(p[1]);
  plumb::daemon::setup_logging({"warning", 0, p[1]});
  spdlog::info("hidden");
  spdlog::warn("w");
  spdlog::warn("w");
  EXPECT_EQ(drain(p[0]), "<4>plumbd: warning: w\n<4>plumbd: warning: w\n");
  close(p[0]);
  close(p[1]);
}

// Issue 13: on a terminal, a pipe or a file (no JOURNAL_STREAM, or one naming another
// stream) the lines carry no "<N>" prefix.
TEST(Logging, NoPriorityPrefixUnlessTheFdIsTheJournalStream) {
  int p[2];
  ASSERT_EQ(pipe2(p, O_NONBLOCK), 0);
  int other[2];
  ASSERT_EQ(pipe2(other, O_NONBLOCK), 0);
  ASSERT_EQ(unsetenv("JOURNAL_STREAM"), 0);
  EXPECT_FALSE(plumb::daemon::is_journal_stream(p[1]));
  plumb::daemon::setup_logging({"info", 0, p[1]});
  spdlog::error("on a terminal");
  pretend_journal(other[1]);  // the journal is some other stream (inherited, say)
  EXPECT_FALSE(plumb::daemon::is_journal_stream(p[1]));
  plumb::daemon::setup_logging({"info", 0, p[1]});
  spdlog::warn("not the journal");
  ASSERT_EQ(setenv("JOURNAL_STREAM", "garbage", 1), 0);
  EXPECT_FALSE(plumb::daemon::is_journal_stream(p[1]));
  pretend_journal(p[1]);
  EXPECT_TRUE(plumb::daemon::is_journal_stream(p[1]));
  plumb::daemon::setup_logging({"info", 0, p[1]});
  spdlog::warn("journal");
  EXPECT_EQ(drain(p[0]),
            "plumbd: error: on a terminal\n"
            "plumbd: warning: not the journal\n"
            "<4>plumbd: warning: journal\n");
  ASSERT_EQ(unsetenv("JOURNAL_STREAM"), 0);
  for (int fd : {p[0], p[1], other[0], other[1]}) close(fd);
}

}  // namespace
