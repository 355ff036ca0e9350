// SPDX-License-Identifier: Apache-2.0
// Test support: the real plumbd polling one simulated sensor (plumbsim), for the socket and
// clock fault tests, plus a /proc helper.
#pragma once

#include <poll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "process_util.hpp"
#include "raw_conn.hpp"
#include "rig.hpp"
#include "socket_client.hpp"
#include "tower_toml.hpp"

namespace plumb::testing {

using namespace std::chrono_literals;

inline const std::string kScenario = one_bus_scenario_json(11, R"(
      {"id": "jy", "preset": "jingyan-tll90s", "address": 1,
       "tilt": {"x_deg": 0.05, "y_deg": -0.03}, "noise_deg": 0.001})");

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
    std::filesystem::create_directories(dir_ / "state");
    std::ofstream(dir_ / "scenario.json") << scenario;
    std::ofstream(dir_ / "plumbd.toml")
        << tower_toml("limits") + modbus_bus_toml(dir_ / "bus/bus0") + sensor_toml("jy", 1) +
               storage_socket_toml(dir_ / "state/plumb.db", socket(), "durability_window_s = 1\n") +
               socket_extra;
    sim_ = std::make_unique<SimProcess>(dir_, dir_ / "scenario.json");
    if (sim_->ready()) start_daemon();
  }
  // Stops plumbd (SIGTERM) and starts it again on the same configuration and database;
  // true when it is ready again.
  bool restart() {
    if (stop() != 0) return false;
    start_daemon();
    return ready_;
  }
  // Starts plumbd again after stop() (the test changes something in between); true when it
  // is ready.
  bool start() {
    if (daemon_) return false;
    start_daemon();
    return ready_;
  }
  // SIGKILL of plumbd (no orderly stop) and a start on the same configuration and database;
  // true when it is ready again.
  bool kill_and_restart() {
    if (!daemon_) return false;
    daemon_->kill_hard();
    start_daemon();
    return ready_;
  }
  [[nodiscard]] bool ready() const { return ready_; }
  [[nodiscard]] std::string socket() const { return dir_ / "plumbd.sock"; }
  [[nodiscard]] pid_t pid() const { return daemon_ ? daemon_->pid() : -1; }
  [[nodiscard]] std::string log() const { return plumb::testing::read_file(dir_ / "d.err"); }
  [[nodiscard]] const TempDir& dir() const { return dir_; }
  // SIGTERM and the exit status (-1: did not stop within 20 s).
  int stop() {
    if (!daemon_) return -1;
    const int rc = daemon_->stop();
    daemon_.reset();
    return rc;
  }

 private:
  void start_daemon() {
    daemon_ = std::make_unique<DaemonProcess>(dir_, dir_ / "plumbd.toml", env_);
    ready_ = wait_latest(socket(), 60s);
  }

  std::map<std::string, std::string> env_;
  TempDir dir_;
  std::unique_ptr<SimProcess> sim_;
  std::unique_ptr<DaemonProcess> daemon_;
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

}  // namespace plumb::testing
