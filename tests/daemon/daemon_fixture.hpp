// SPDX-License-Identifier: Apache-2.0
// Test helper: the real plumbd polling one simulated sensor (plumbsim), for the socket and
// clock fault tests, plus small raw-socket and /proc helpers.
#pragma once

#include <poll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "process_util.hpp"
#include "socket_client.hpp"

namespace plumb::testing {

using namespace std::chrono_literals;

inline const char* kScenario = R"({
  "seed": 11,
  "buses": [{
    "name": "bus0", "baud": 115200, "turnaround_ms": 2,
    "sensors": [
      {"id": "jy", "preset": "jingyan-tll90s", "address": 1,
       "tilt": {"x_deg": 0.05, "y_deg": -0.03}, "noise_deg": 0.001}
    ]
  }]
})";

// plumbd polling one simulated sensor, with `socket_extra` appended to its [socket] table;
// `scenario` replaces kScenario (the same sensor "jy" on bus0, e.g. with a drift).
class Daemon {
 public:
  explicit Daemon(const std::string& socket_extra,
                  const std::map<std::string, std::string>& env = {},
                  const std::string& scenario = kScenario)
      : env_(env) {
    // The directory is searched by the unprivileged users of the access tests.
    ::chmod(dir_.path().c_str(), 0755);
    std::system(("mkdir -p '" + dir_ / "state" + "' '" + dir_ / "bus" + "'").c_str());
    std::ofstream(dir_ / "scenario.json") << scenario;
    std::ofstream(dir_ / "plumbd.toml") << R"([tower]
id = "limits"
x_azimuth_deg = 0.0
height_m = 30.0
[[level]]
name = "L1"
height_m = 10.0
[[bus]]
name = "bus0"
protocol = "modbus-rtu"
device = ")" + dir_ / "bus/bus0" + R"("
baud = 115200
response_timeout_ms = 200
[[sensor]]
id = "jy"
bus = "bus0"
level = "L1"
driver = "jingyan-tll90s"
address = 1
poll_interval_ms = 200
[storage]
path = ")" + dir_ / "state/plumb.db" + R"("
durability_window_s = 1
[socket]
path = ")" + socket() + R"("
)" + socket_extra;
    sim_ = std::make_unique<Child>(
        std::vector<std::string>{PLUMBSIM_PATH, "--scenario", dir_ / "scenario.json", "--link-dir",
                                 dir_ / "bus"},
        std::map<std::string, std::string>{}, dir_ / "sim.out", dir_ / "sim.err");
    if (!plumb::testing::wait_for_text(dir_ / "sim.out", "\"bus\":\"bus0\"", 20s)) return;
    start_daemon();
  }
  // Stops plumbd (SIGTERM) and starts it again on the same configuration and database;
  // true when it is ready again.
  bool restart() {
    if (stop() != 0) return false;
    start_daemon();
    return ready_;
  }
  // SIGKILL of plumbd (no orderly stop) and a start on the same configuration and database;
  // true when it is ready again.
  bool kill_and_restart() {
    if (!daemon_) return false;
    daemon_->signal(SIGKILL);
    (void)daemon_->wait(20s);
    daemon_.reset();
    start_daemon();
    return ready_;
  }
  ~Daemon() {
    if (daemon_) {
      daemon_->signal(SIGTERM);
      (void)daemon_->wait(20s);
    }
    if (sim_) {
      sim_->signal(SIGTERM);
      (void)sim_->wait(10s);
    }
  }
  [[nodiscard]] bool ready() const { return ready_; }
  [[nodiscard]] std::string socket() const { return dir_ / "plumbd.sock"; }
  [[nodiscard]] pid_t pid() const { return daemon_ ? daemon_->pid() : -1; }
  [[nodiscard]] std::string log() const { return plumb::testing::read_file(dir_ / "d.err"); }
  [[nodiscard]] const TempDir& dir() const { return dir_; }
  // SIGTERM and the exit status (-1: did not stop within 20 s).
  int stop() {
    if (!daemon_) return -1;
    daemon_->signal(SIGTERM);
    const int rc = daemon_->wait(20s);
    daemon_.reset();
    return rc;
  }

 private:
  void start_daemon() {
    ready_ = false;
    daemon_ = std::make_unique<Child>(
        std::vector<std::string>{PLUMBD_PATH, "--config", dir_ / "plumbd.toml"}, env_,
        dir_ / "d.out", dir_ / "d.err");
    const auto end = std::chrono::steady_clock::now() + 60s;
    while (std::chrono::steady_clock::now() < end) {
      auto r = plumb::testing::request(socket(), "latest", {}, 2s);
      if (r && r->value("ok", false) && !(*r)["result"]["samples"].empty()) {
        ready_ = true;
        return;
      }
      std::this_thread::sleep_for(100ms);
    }
  }

  std::map<std::string, std::string> env_;
  TempDir dir_;
  std::unique_ptr<Child> sim_;
  std::unique_ptr<Child> daemon_;
  bool ready_ = false;
};

// A field of /proc/PID/status in kB (VmRSS, VmHWM), -1 when absent.
inline long status_kb(pid_t pid, const std::string& field) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(field + ":", 0) == 0) return std::stol(line.substr(field.size() + 1));
  }
  return -1;
}

inline int connect_to(const std::string& path, bool nonblocking) {
  const int fd =
      ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC | (nonblocking ? SOCK_NONBLOCK : 0), 0);
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  std::strncpy(a.sun_path, path.c_str(), sizeof(a.sun_path) - 1);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

// What arrives on fd within timeout: a line, "" for EOF, nullopt for nothing.
inline std::optional<std::string> read_line(int fd, std::chrono::milliseconds timeout) {
  std::string got;
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (got.find('\n') == std::string::npos) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        end - std::chrono::steady_clock::now());
    if (left.count() <= 0) return std::nullopt;
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(left.count())) <= 0) return std::nullopt;
    char b[4096];
    const ssize_t n = ::recv(fd, b, sizeof b, 0);
    if (n <= 0) return got;  // EOF (or reset): what came so far
    got.append(b, static_cast<std::size_t>(n));
  }
  return got.substr(0, got.find('\n'));
}

}  // namespace plumb::testing
