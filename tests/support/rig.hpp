// SPDX-License-Identifier: Apache-2.0
// Test support: the real plumbsim on ptys and the real plumbd on a configuration, started
// in a TempDir, each wait for readiness a condition with a bound (never a fixed sleep).
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <utility>

#include "process_util.hpp"

namespace plumb::testing {

// Writes dir/scenario.json and dir/plumbd.toml and creates dir/state (the usual database
// directory of the system tests).
void write_rig_files(const TempDir& dir, const std::string& scenario_json,
                     const std::string& config_toml);

// plumbsim on `scenario_path`, its buses linked under dir/bus (created), output in
// dir/sim.out and dir/sim.err; ready once it printed its line for `first_bus`.
class SimProcess {
 public:
  SimProcess(const TempDir& dir, const std::string& scenario_path,
             std::chrono::milliseconds ready_within = std::chrono::seconds(20),
             const std::string& first_bus = "bus0");
  ~SimProcess();
  SimProcess(const SimProcess&) = delete;
  SimProcess& operator=(const SimProcess&) = delete;
  [[nodiscard]] bool ready() const { return ready_; }
  // What plumbsim wrote to stderr (for a failure message).
  [[nodiscard]] std::string err() const { return read_file(err_path_); }
  // SIGTERM and the exit status (-1: did not stop within 20 s).
  int stop();

 private:
  std::string err_path_;
  std::unique_ptr<Child> child_;
  bool ready_ = false;
};

// plumbd --config `config_path` with `env`, output in dir/d.out and dir/d.err.
class DaemonProcess {
 public:
  DaemonProcess(const TempDir& dir, const std::string& config_path,
                const std::map<std::string, std::string>& env = {});
  ~DaemonProcess();
  DaemonProcess(const DaemonProcess&) = delete;
  DaemonProcess& operator=(const DaemonProcess&) = delete;
  [[nodiscard]] pid_t pid() const { return child_ ? child_->pid() : -1; }
  void signal(int sig) const {
    if (child_) child_->signal(sig);
  }
  // SIGTERM and the exit status (-1: did not stop within `within`).
  int stop(std::chrono::milliseconds within = std::chrono::seconds(20));
  // SIGKILL, no orderly stop.
  void kill_hard();

 private:
  std::unique_ptr<Child> child_;
};

// Polls `latest` on `socket` until a sample is there; false after `bound`.
bool wait_latest(const std::string& socket, std::chrono::milliseconds bound);

// Polls `status` on `socket` until health.samples_committed reaches `at_least`; that count,
// or -1 after `bound`.
std::int64_t wait_committed(const std::string& socket, std::uint64_t at_least,
                            std::chrono::milliseconds bound = std::chrono::seconds(60));

// What a program run to completion left: its exit status (-1 when it did not exit) and output.
struct CliRun {
  int exit_code = -1;
  std::string out;
  std::string err;
};

// plumbctl `args` (shell words, quoted by the caller), stdout to `out_path` and stderr to
// `err_path`, both read back; `env_words` (shell words, e.g. "COLUMNS=100 ") before it.
CliRun run_plumbctl(const std::string& args, const std::string& out_path,
                    const std::string& err_path, const std::string& env_words = "");

// plumbctl `args` (shell words) with PLUMB_SOCKET=dir/plumbd.sock, stdout to dir/ctl.out and
// stderr to dir/ctl.err: (exit status, stdout).
std::pair<int, std::string> plumbctl(const TempDir& dir, const std::string& args);

}  // namespace plumb::testing
