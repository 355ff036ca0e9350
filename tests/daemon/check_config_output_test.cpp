// SPDX-License-Identifier: Apache-2.0
// Issue 13: a bus-capacity error is printed once, on a line of its own (README "--check-config",
// docs/config.md), by the real plumbd on both of its streams: `--check-config FILE` with the
// file named by its full path and by a relative one, a foreground start `--config FILE`, the
// same with stderr as the journal's stream (the "<3>" priority prefix), and a refused reload
// (`plumbctl reload` and plumbd's log). The issue saw the message twice, once with the full
// path and once with the short name, glued together; each run here captures stdout and
// stderr apart and compares them whole.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "daemon_fixture.hpp"

namespace {

using plumb::testing::TempDir;

std::size_t count_of(const std::string& text, const std::string& needle) {
  std::size_t n = 0;
  for (auto p = text.find(needle); p != std::string::npos; p = text.find(needle, p + 1)) ++n;
  return n;
}

// Two sensors polled every 20 ms on one 115200-baud bus: about 25 ms a transaction (frame
// sizes, the 3.5-character silences and turnaround_ms = 20: docs/config.md), so they need
// well over 100 % of the bus time.
std::string overloaded_config(const TempDir& dir) {
  using namespace plumb::testing;
  return tower_toml("cap") + modbus_bus_toml(dir / "bus/bus0") + sensor_toml("s1", 1, 20) +
         sensor_toml("s2", 2, 20) +
         storage_socket_toml(dir / "state/plumb.db", dir / "plumbd.sock");
}

// The 1-based line of `text` that starts with `key`.
int line_of(const std::string& text, const std::string& key) {
  int line = 1;
  for (std::size_t at = 0; at < text.size(); at = text.find('\n', at) + 1, ++line) {
    if (text.compare(at, key.size(), key) == 0) return line;
    if (text.find('\n', at) == std::string::npos) break;
  }
  return -1;
}

// The start of the one line plumbd prints for the capacity problem, the file as `shown_path`
// and `baud_line` the line of the bus's baud key.
std::string capacity_line(const std::string& shown_path, int baud_line) {
  return "plumbd: error: " + shown_path + ":" + std::to_string(baud_line) +
         ": key 'bus[0].baud': bus 'bus0' cannot serve its sensors' poll intervals: they need ";
}

struct Run {
  int exit_code = -1;
  std::string out, err;
};

// `words` (shell words) run in `cwd`, stdout and stderr to files of their own, read back;
// stderr is appended to dir/err (created first, so that its inode is known beforehand).
Run run_in(const TempDir& dir, const std::string& cwd, const std::string& words) {
  std::ofstream(dir / "err", std::ios::trunc).close();
  const std::string cmd = "cd '" + cwd + "' && " + words + " > '" + dir / "out" + "' 2>> '" +
                          dir / "err" + "' < /dev/null";
  const int st = std::system(cmd.c_str());
  Run r;
  r.exit_code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  r.out = plumb::testing::read_file(dir / "out");
  r.err = plumb::testing::read_file(dir / "err");
  return r;
}

// The capacity problem and nothing else: stdout empty, stderr exactly one line that starts
// with `line_start` and ends in its newline.
void expect_once(const Run& r, const std::string& line_start, const std::string& what) {
  EXPECT_EQ(r.exit_code, 1) << what;
  EXPECT_EQ(r.out, "") << what;
  EXPECT_EQ(r.err.rfind(line_start, 0), 0u) << what << ":\n" << r.err;
  EXPECT_EQ(count_of(r.err, "cannot serve"), 1u) << what << ":\n" << r.err;
  EXPECT_EQ(count_of(r.err, "plumbd: "), 1u) << what << ":\n" << r.err;
  EXPECT_EQ(count_of(r.err, "\n"), 1u) << what << ":\n" << r.err;
  EXPECT_TRUE(!r.err.empty() && r.err.back() == '\n') << what << ":\n" << r.err;
  EXPECT_NE(r.err.find("; lengthen poll_interval_ms\n"), std::string::npos) << what;
}

TEST(CheckConfigOutput, BusCapacityErrorIsPrintedOnceOnItsOwnLine) {
  TempDir dir;
  std::filesystem::create_directories(dir / "conf");
  const std::string path = dir / "conf/plumbd.toml";
  const std::string text = overloaded_config(dir);
  std::ofstream(path) << text;
  const int baud = line_of(text, "baud = ");
  ASSERT_GT(baud, 0) << text;
  const std::string plumbd = std::string("'") + PLUMBD_PATH + "'";

  expect_once(run_in(dir, "/", plumbd + " --check-config '" + path + "'"),
              capacity_line(path, baud), "--check-config FULL_PATH");
  expect_once(run_in(dir, dir / "conf", plumbd + " --check-config plumbd.toml"),
              capacity_line("plumbd.toml", baud), "--check-config plumbd.toml");
  expect_once(run_in(dir, dir / "conf", plumbd + " --check-config ./plumbd.toml"),
              capacity_line("./plumbd.toml", baud), "--check-config ./plumbd.toml");
  expect_once(run_in(dir, "/", plumbd + " --config '" + path + "'"), capacity_line(path, baud),
              "--config FULL_PATH (foreground start)");

  // stderr as the journal's stream: the same line once, with its priority prefix.
  std::ofstream(dir / "err", std::ios::trunc).close();
  struct stat st {};
  ASSERT_EQ(::stat((dir / "err").c_str(), &st), 0);
  const std::string journal =
      "JOURNAL_STREAM=" + std::to_string(st.st_dev) + ":" + std::to_string(st.st_ino) + " ";
  expect_once(run_in(dir, "/", journal + plumbd + " --check-config '" + path + "'"),
              "<3>" + capacity_line(path, baud), "--check-config under the journal");
}

TEST(CheckConfigOutput, RefusedReloadSaysTheCapacityErrorOnce) {
  plumb::testing::Daemon d("");
  ASSERT_TRUE(d.ready()) << d.log();
  const std::string path = d.dir() / "plumbd.toml";
  std::string text = plumb::testing::read_file(path);
  const std::string every = "poll_interval_ms = 200\n";
  ASSERT_NE(text.find(every), std::string::npos) << text;
  text.replace(text.find(every), every.size(), "poll_interval_ms = 20\n");
  std::ofstream(path) << text;
  const std::size_t logged_before = count_of(d.log(), "cannot serve");
  auto r = plumb::testing::run_plumbctl("reload --socket '" + d.socket() + "'", d.dir() / "ctl.out",
                                        d.dir() / "ctl.err");
  EXPECT_EQ(r.exit_code, 3) << r.out << r.err;
  EXPECT_EQ(r.out, "");
  EXPECT_EQ(r.err.rfind("plumbctl: reload refused: " + path +
                            " is invalid; the running configuration stays\n",
                        0),
            0u)
      << r.err;
  EXPECT_EQ(count_of(r.err, "cannot serve"), 1u) << r.err;
  EXPECT_EQ(count_of(r.err, "\n"), 2u) << r.err;
  EXPECT_NE(r.err.find("\n" + path + ":"), std::string::npos) << r.err;
  // plumbd's log: the refusal and the problem, each once, each on its own line.
  const std::string log = d.log();
  EXPECT_EQ(count_of(log, "cannot serve") - logged_before, 1u) << log;
  EXPECT_NE(log.find("plumbd: error: " + path + ":"), std::string::npos) << log;
}

}  // namespace
