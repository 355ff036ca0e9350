// SPDX-License-Identifier: Apache-2.0
// plumbd under a simulated service manager: the test binds its own NOTIFY_SOCKET and sets
// WATCHDOG_USEC, then checks READY, STATUS, WATCHDOG, RELOADING/READY, the watchdog going
// silent when the scheduler stalls (test hook), and STOPPING on SIGTERM.
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/un.h>

#include <algorithm>
#include <fstream>
#include <string>
#include <vector>

#include "process_util.hpp"

namespace {

using plumb::testing::Child;
using plumb::testing::TempDir;
using namespace std::chrono_literals;

class NotifySocket {
 public:
  explicit NotifySocket(const std::string& path) : path_(path) {
    fd_ = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    path_.copy(addr.sun_path, sizeof(addr.sun_path) - 1);
    EXPECT_EQ(bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)), 0);
  }
  ~NotifySocket() { close(fd_); }
  NotifySocket(const NotifySocket&) = delete;
  NotifySocket& operator=(const NotifySocket&) = delete;

  // Collects every datagram that arrives within `window`.
  std::vector<std::string> collect(std::chrono::milliseconds window) const {
    std::vector<std::string> out;
    const auto end = std::chrono::steady_clock::now() + window;
    while (std::chrono::steady_clock::now() < end) {
      timeval tv{0, 50'000};
      setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
      char buf[4096];
      const ssize_t n = recv(fd_, buf, sizeof(buf), 0);
      if (n > 0) out.emplace_back(buf, static_cast<std::size_t>(n));
    }
    return out;
  }
  // Waits until a datagram starting with `prefix` arrives; returns it, or "" on timeout.
  std::string wait_for(const std::string& prefix, std::chrono::milliseconds timeout,
                       std::vector<std::string>* seen = nullptr) const {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < end) {
      std::string found;
      for (auto& m : collect(100ms)) {  // keep the whole window: later messages matter too
        if (seen != nullptr) seen->push_back(m);
        if (found.empty() && m.rfind(prefix, 0) == 0) found = m;
      }
      if (!found.empty()) return found;
    }
    return {};
  }

 private:
  std::string path_;
  int fd_ = -1;
};

std::size_t count_prefix(const std::vector<std::string>& v, const std::string& prefix) {
  std::size_t n = 0;
  for (const auto& m : v) n += m.rfind(prefix, 0) == 0 ? 1 : 0;
  return n;
}

TEST(Systemd, NotifyProtocolAndWatchdog) {
  TempDir dir;
  NotifySocket notify(dir / "notify.sock");
  std::system(("mkdir -p '" + dir / "bus" + "' '" + dir / "state" + "'").c_str());
  Child sim(
      {PLUMBSIM_PATH, "--scenario", std::string(PLUMB_SOURCE_DIR) + "/sim/scenarios/tower3.json",
       "--link-dir", dir / "bus"},
      {}, dir / "sim.out", dir / "sim.err");
  ASSERT_TRUE(plumb::testing::wait_for_text(dir / "sim.out", "\"bus\":\"bus1\"", 10s));

  // The embedded default configuration, pointed at this test's directories.
  Child daemon({PLUMBD_PATH, "--test-stall-on-usr2"},
               {{"NOTIFY_SOCKET", dir / "notify.sock"},
                {"WATCHDOG_USEC", "1000000"},
                {"PLUMB_BUS_DIR", dir / "bus"},
                {"STATE_DIRECTORY", dir / "state"},
                {"RUNTIME_DIRECTORY", dir.path()}},
               dir / "d.out", dir / "d.err", "WATCHDOG_PID");

  std::vector<std::string> seen;
  ASSERT_EQ(notify.wait_for("READY=1", 15s, &seen), "READY=1")
      << plumb::testing::read_file(dir / "d.err");
  EXPECT_GE(count_prefix(seen, "STATUS="), 1u);

  // Watchdog interval 1 s: fed at least every 0.5 s while the scheduler ticks.
  auto window = notify.collect(2000ms);
  EXPECT_GE(count_prefix(window, "WATCHDOG=1"), 3u);
  bool status_names_sensors = false;
  for (const auto& m : window) {
    if (m.rfind("STATUS=", 0) == 0 && m.find("4 sensors") != std::string::npos) {
      status_names_sensors = true;
    }
  }
  seen.clear();
  // STATUS is re-sent on change or every 10 s; ask for it by reloading below as well.

  // SIGHUP: RELOADING=1 then READY=1.
  daemon.signal(SIGHUP);
  std::vector<std::string> reload;
  ASSERT_NE(notify.wait_for("RELOADING=1", 10s, &reload), "");
  // READY=1 may have come in the same receive window as RELOADING=1.
  const auto reloading = std::find_if(reload.begin(), reload.end(), [](const std::string& m) {
    return m.rfind("RELOADING=1", 0) == 0;
  });
  const bool ready_seen =
      std::any_of(reloading, reload.end(), [](const std::string& m) { return m == "READY=1"; });
  if (!ready_seen) {
    EXPECT_EQ(notify.wait_for("READY=1", 10s, &reload), "READY=1");
  }
  for (const auto& m : reload) {
    if (m.rfind("STATUS=", 0) == 0 && m.find("4 sensors") != std::string::npos) {
      status_names_sensors = true;
    }
  }
  auto after = notify.collect(1500ms);
  EXPECT_GE(count_prefix(after, "WATCHDOG=1"), 2u);
  for (const auto& m : after) {
    if (m.rfind("STATUS=", 0) == 0 && m.find("4 sensors") != std::string::npos) {
      status_names_sensors = true;
    }
  }

  // The stall hook stops the scheduler heartbeat: after the stall limit (10 s) the watchdog
  // is no longer fed, while the process keeps running.
  daemon.signal(SIGUSR2);
  bool status_says_stalled = false;
  auto transition = notify.collect(10'500ms);
  auto stalled = notify.collect(2000ms);
  EXPECT_EQ(count_prefix(stalled, "WATCHDOG=1"), 0u);
  for (const auto* batch : {&transition, &stalled}) {
    for (const auto& m : *batch) {
      if (m.find("SCHEDULER STALLED") != std::string::npos) status_says_stalled = true;
    }
  }

  daemon.signal(SIGTERM);
  std::vector<std::string> end;
  EXPECT_EQ(notify.wait_for("STOPPING=1", 10s, &end), "STOPPING=1");
  EXPECT_EQ(daemon.wait(20s), 0) << plumb::testing::read_file(dir / "d.err");
  for (const auto& m : end) {
    if (m.find("SCHEDULER STALLED") != std::string::npos) status_says_stalled = true;
  }
  EXPECT_TRUE(status_names_sensors);
  EXPECT_TRUE(status_says_stalled);
  sim.signal(SIGTERM);
  sim.wait(10s);
}

}  // namespace
