// SPDX-License-Identifier: Apache-2.0
// The real plumbd and plumbsim binaries against greedy clients (issue 17, items 6 and 7):
// clients that pipeline requests and never read their replies cost a bounded amount of
// memory, given back when they leave; a read-only user cannot take the slots kept for root
// and the admin group, nor more than its per-uid share; an idle connection is closed, a
// watcher is not (docs/protocol.md, Transport).
#include <fcntl.h>
#include <grp.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "daemon_fixture.hpp"
#include "process_util.hpp"
#include "socket_client.hpp"

namespace {

using json = nlohmann::json;
using plumb::testing::Child;
using plumb::testing::connect_to;
using plumb::testing::Daemon;
using plumb::testing::read_line;
using plumb::testing::status_kb;
using plumb::testing::TempDir;
using namespace std::chrono_literals;

// Sixty-four clients pipeline 30,000 `status` requests each and never read: the daemon's
// peak RSS stays under 32 MiB, other clients are still answered, and after they leave the
// memory is given back. Before the fix one such client took RSS from 9.4 to 34.6 MB.
TEST(SocketLimits, NonReadingClientsCostBoundedMemory) {
#if defined(__SANITIZE_ADDRESS__)
  // ASan keeps freed memory in its quarantine (256 MiB by default) and pads every block, so
  // the daemon's RSS measures the sanitizer, not plumbd's buffers: the bound is checked in
  // the ordinary build only.
  GTEST_SKIP() << "RSS bounds are meaningless under AddressSanitizer";
#endif
  Daemon d("max_clients = 80\n");
  ASSERT_TRUE(d.ready()) << d.log();
  const long base_kb = status_kb(d.pid(), "VmRSS");
  std::string requests;
  for (int i = 0; i < 30'000; ++i)
    requests += R"({"id":)" + std::to_string(i) +
                R"(,"method":"status"})"
                "\n";
  std::vector<int> fds;
  std::vector<std::size_t> sent;
  for (int i = 0; i < 64; ++i) {
    const int fd = connect_to(d.socket(), true);
    ASSERT_GE(fd, 0);
    fds.push_back(fd);
    sent.push_back(0);
  }
  // Push until every client has sent all or the daemon has stopped taking any for 3 s.
  auto last_progress = std::chrono::steady_clock::now();
  long peak_kb = 0;
  while (std::chrono::steady_clock::now() - last_progress < 3s) {
    bool all_sent = true;
    for (std::size_t i = 0; i < fds.size(); ++i) {
      if (sent[i] == requests.size()) continue;
      all_sent = false;
      const ssize_t w = ::send(fds[i], requests.data() + sent[i], requests.size() - sent[i],
                               MSG_NOSIGNAL | MSG_DONTWAIT);
      if (w > 0) {
        sent[i] += static_cast<std::size_t>(w);
        last_progress = std::chrono::steady_clock::now();
      }
    }
    peak_kb = std::max(peak_kb, status_kb(d.pid(), "VmRSS"));
    if (all_sent) break;
    std::this_thread::sleep_for(10ms);  // paces the producer while the daemon holds back replies
  }
  // The daemon goes on answering other clients while they wait.
  auto r = plumb::testing::request(d.socket(), "status", {}, 10s);
  ASSERT_TRUE(r) << d.log();
  EXPECT_TRUE(r->value("ok", false)) << r->dump();
  const long hwm_kb = status_kb(d.pid(), "VmHWM");
  std::size_t total_sent = 0;
  for (auto s : sent) total_sent += s;
  RecordProperty("base_rss_kb", std::to_string(base_kb));
  RecordProperty("peak_rss_kb", std::to_string(std::max(peak_kb, hwm_kb)));
  EXPECT_LT(std::max(peak_kb, hwm_kb), 32 * 1024)
      << "base " << base_kb << " kB; " << total_sent << " request bytes taken";
  for (int fd : fds) ::close(fd);
  // Given back: within 10 s the RSS is within 4 MiB of where it started.
  long after_kb = 0;
  const auto end = std::chrono::steady_clock::now() + 10s;
  do {
    std::this_thread::sleep_for(100ms);
    after_kb = status_kb(d.pid(), "VmRSS");
  } while (after_kb > base_kb + 4096 && std::chrono::steady_clock::now() < end);
  EXPECT_LE(after_kb, base_kb + 4096) << "base " << base_kb << " kB";
}

// Back-pressure loses nothing: 5,000 pipelined requests read only after all were sent get
// all 5,000 replies, in order.
TEST(SocketLimits, PipelinedRepliesHeldBackArriveInOrder) {
  Daemon d("");
  ASSERT_TRUE(d.ready()) << d.log();
  const int fd = connect_to(d.socket(), false);
  ASSERT_GE(fd, 0);
  constexpr int kN = 5000;
  std::thread writer([fd] {
    std::string requests;
    for (int i = 0; i < kN; ++i)
      requests += R"({"id":)" + std::to_string(i) +
                  R"(,"method":"sensors"})"
                  "\n";
    std::size_t off = 0;
    while (off < requests.size()) {
      const ssize_t w = ::send(fd, requests.data() + off, requests.size() - off, MSG_NOSIGNAL);
      if (w <= 0) return;
      off += static_cast<std::size_t>(w);
    }
  });
  std::this_thread::sleep_for(500ms);  // let replies queue up unread (not a wait for a condition)
  std::string buf;
  int next = 0;
  const auto end = std::chrono::steady_clock::now() + 60s;
  while (next < kN && std::chrono::steady_clock::now() < end) {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 1000) <= 0) continue;
    char b[65536];
    const ssize_t n = ::recv(fd, b, sizeof b, 0);
    if (n <= 0) break;
    buf.append(b, static_cast<std::size_t>(n));
    for (auto nl = buf.find('\n'); nl != std::string::npos; nl = buf.find('\n')) {
      const auto j = json::parse(buf.substr(0, nl));
      buf.erase(0, nl + 1);
      ASSERT_EQ(j["id"], next) << j.dump();
      ASSERT_TRUE(j.value("ok", false)) << j.dump();
      ++next;
    }
  }
  writer.join();
  ::close(fd);
  EXPECT_EQ(next, kN);
}

// Opens up to `n` connections as the calling user and checks that the first of them past
// `expect_open` is refused with `refusal` in the message; holds them until `release` is
// readable. Exit codes: 0 as expected, 1-9 what went wrong.
int hold_connections(const std::string& path, int n, int expect_open, const std::string& refusal,
                     int ready_fd, int release_fd) {
  std::vector<int> fds;
  for (int i = 0; i < n; ++i) {
    const int fd = connect_to(path, false);
    if (fd < 0) return 1;
    fds.push_back(fd);
    // Each accepted connection answers; a refused one gets one error line and EOF.
    const std::string req = R"({"id":1,"method":"status"})"
                            "\n";
    // A refused connection may be closed before the request arrives (EPIPE): its error
    // line is read all the same.
    const bool sent =
        ::send(fd, req.data(), req.size(), MSG_NOSIGNAL) == static_cast<ssize_t>(req.size());
    if (!sent && i < expect_open) return 2;
    auto line = read_line(fd, 10s);
    if (!line) return 3;
    const auto j = json::parse(*line, nullptr, false);
    if (j.is_discarded()) return 4;
    const bool ok = j.value("ok", false);
    if (i < expect_open && !ok) return 5;
    if (i == expect_open) {
      if (ok) return 6;
      if (j["error"].value("name", "") != "too_many_clients") return 7;
      if (j["error"].value("message", "").find(refusal) == std::string::npos) return 8;
      break;
    }
  }
  if (::write(ready_fd, "r", 1) != 1) return 9;
  char c;
  (void)!::read(release_fd, &c, 1);  // until the parent closes its end
  return 0;
}

struct Held {
  int ready[2] = {-1, -1};
  int release[2] = {-1, -1};
  pid_t pid = -1;
};

// Starts hold_connections as uid in a child; returns once it holds them (or failed).
Held hold_as(uid_t uid, gid_t gid, const std::string& path, int n, int expect_open,
             const std::string& refusal) {
  Held h;
  if (pipe(h.ready) != 0 || pipe(h.release) != 0) return h;
  h.pid = fork();
  if (h.pid == 0) {
    ::close(h.ready[0]);
    ::close(h.release[1]);
    if (setgroups(0, nullptr) != 0 || setgid(gid) != 0 || setuid(uid) != 0) _exit(90);
    _exit(hold_connections(path, n, expect_open, refusal, h.ready[1], h.release[0]));
  }
  ::close(h.ready[1]);
  ::close(h.release[0]);
  pollfd p{h.ready[0], POLLIN, 0};
  (void)::poll(&p, 1, 30'000);
  return h;
}

// Lets the holder go; returns its exit status.
int release(Held& h) {
  ::close(h.release[1]);
  ::close(h.ready[0]);
  int status = 0;
  waitpid(h.pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 100;
}

constexpr gid_t kNogroup = 65534;

// A read-only user holding every connection it may get leaves root the reserved slots.
// Before the fix, its 8 connections made root's status fail with "8 clients connected already".
TEST(SocketLimits, ReadOnlyUserCannotLockRootOut) {
  if (geteuid() != 0) GTEST_SKIP() << "needs root to act as another user";
  if (getgrgid(kNogroup) == nullptr) GTEST_SKIP() << "no group 65534";
  const std::string nogroup = getgrgid(kNogroup)->gr_name;
  Daemon d("read_group = \"" + nogroup +
           "\"\nadmin_group = \"root\"\nmode = \"0660\"\nmax_clients = 8\n"
           "reserved_admin_clients = 2\nmax_clients_per_uid = 8\n");
  ASSERT_TRUE(d.ready()) << d.log();
  Held h = hold_as(65534, kNogroup, d.socket(), 8, 6, "kept for root");
  for (int i = 0; i < 2; ++i) {
    auto r = plumb::testing::request(d.socket(), "status", {}, 10s);
    ASSERT_TRUE(r) << d.log();
    EXPECT_TRUE(r->value("ok", false)) << r->dump();
  }
  EXPECT_EQ(release(h), 0) << "see hold_connections for the code; log:\n" << d.log();
}

// One uid may hold max_clients_per_uid connections; another uid still gets one.
TEST(SocketLimits, ConnectionsPerUidAreCapped) {
  if (geteuid() != 0) GTEST_SKIP() << "needs root to act as other users";
  if (getgrgid(kNogroup) == nullptr) GTEST_SKIP() << "no group 65534";
  const std::string nogroup = getgrgid(kNogroup)->gr_name;
  Daemon d("read_group = \"" + nogroup +
           "\"\nadmin_group = \"root\"\nmax_clients = 16\nreserved_admin_clients = 2\n"
           "max_clients_per_uid = 3\n");
  ASSERT_TRUE(d.ready()) << d.log();
  Held h = hold_as(65534, kNogroup, d.socket(), 4, 3, "max_clients_per_uid");
  Held other = hold_as(65533, kNogroup, d.socket(), 1, 1, "");
  EXPECT_EQ(release(other), 0);
  EXPECT_EQ(release(h), 0) << d.log();
}

// socket.idle_timeout_s: a silent connection is closed, a watcher is kept.
TEST(SocketLimits, IdleConnectionsAreClosedWatchersAreNot) {
  Daemon d("idle_timeout_s = 1\n");
  ASSERT_TRUE(d.ready()) << d.log();
  const int idle = connect_to(d.socket(), false);
  ASSERT_GE(idle, 0);
  const int watcher = connect_to(d.socket(), false);
  ASSERT_GE(watcher, 0);
  const std::string req = R"({"id":"w","method":"watch"})"
                          "\n";
  ASSERT_EQ(::send(watcher, req.data(), req.size(), MSG_NOSIGNAL),
            static_cast<ssize_t>(req.size()));
  auto eof = read_line(idle, 15s);
  ASSERT_TRUE(eof.has_value()) << "an idle connection was not closed within 15 s";
  EXPECT_EQ(*eof, "");
  // The watcher still streams well after the timeout.
  std::this_thread::sleep_for(1500ms);  // past one more idle period (the condition is below)
  char b[65536];
  while (::recv(watcher, b, sizeof b, MSG_DONTWAIT) > 0) {
  }
  auto line = read_line(watcher, 5s);
  ASSERT_TRUE(line.has_value());
  EXPECT_NE(line->find("reading"), std::string::npos) << *line;
  ::close(idle);
  ::close(watcher);
  EXPECT_NE(d.log().find("idle for 1 s"), std::string::npos) << d.log();
}

}  // namespace
