// SPDX-License-Identifier: Apache-2.0
#include "rig.hpp"

#include <signal.h>
#include <sys/wait.h>

#include <filesystem>
#include <fstream>
#include <thread>
#include <vector>

#include "socket_client.hpp"

namespace plumb::testing {

using namespace std::chrono_literals;

void write_rig_files(const TempDir& dir, const std::string& scenario_json,
                     const std::string& config_toml) {
  std::filesystem::create_directories(dir / "state");
  std::ofstream(dir / "scenario.json") << scenario_json;
  std::ofstream(dir / "plumbd.toml") << config_toml;
}

SimProcess::SimProcess(const TempDir& dir, const std::string& scenario_path,
                       std::chrono::milliseconds ready_within, const std::string& first_bus)
    : err_path_(dir / "sim.err") {
  std::filesystem::create_directories(dir / "bus");
  child_ =
      std::make_unique<Child>(std::vector<std::string>{PLUMBSIM_PATH, "--scenario", scenario_path,
                                                       "--link-dir", dir / "bus"},
                              std::map<std::string, std::string>{}, dir / "sim.out", err_path_);
  ready_ = wait_for_text(dir / "sim.out", "\"bus\":\"" + first_bus + "\"", ready_within);
}

SimProcess::~SimProcess() {
  if (child_) {
    child_->signal(SIGTERM);
    (void)child_->wait(10s);
  }
}

int SimProcess::stop() {
  if (!child_) return -1;
  child_->signal(SIGTERM);
  const int rc = child_->wait(20s);
  child_.reset();
  return rc;
}

DaemonProcess::DaemonProcess(const TempDir& dir, const std::string& config_path,
                             const std::map<std::string, std::string>& env)
    : child_(std::make_unique<Child>(std::vector<std::string>{PLUMBD_PATH, "--config", config_path},
                                     env, dir / "d.out", dir / "d.err")) {}

DaemonProcess::~DaemonProcess() {
  if (child_) {
    child_->signal(SIGTERM);
    (void)child_->wait(20s);
  }
}

int DaemonProcess::stop(std::chrono::milliseconds within) {
  if (!child_) return -1;
  child_->signal(SIGTERM);
  const int rc = child_->wait(within);
  child_.reset();
  return rc;
}

void DaemonProcess::kill_hard() {
  if (!child_) return;
  child_->signal(SIGKILL);
  (void)child_->wait(20s);
  child_.reset();
}

bool wait_latest(const std::string& socket, std::chrono::milliseconds bound) {
  const auto end = std::chrono::steady_clock::now() + bound;
  while (std::chrono::steady_clock::now() < end) {
    auto r = request(socket, "latest", {}, 2s);
    if (r && r->value("ok", false) && !(*r)["result"]["samples"].empty()) return true;
    std::this_thread::sleep_for(50ms);
  }
  return false;
}

std::int64_t wait_committed(const std::string& socket, std::uint64_t at_least,
                            std::chrono::milliseconds bound) {
  const auto end = std::chrono::steady_clock::now() + bound;
  while (std::chrono::steady_clock::now() < end) {
    if (auto r = request(socket, "status", {}, 2s); r && r->value("ok", false)) {
      const auto c = (*r)["result"]["health"]["samples_committed"].get<std::uint64_t>();
      if (c >= at_least) return static_cast<std::int64_t>(c);
    }
    std::this_thread::sleep_for(50ms);
  }
  return -1;
}

CliRun run_plumbctl(const std::string& args, const std::string& out_path,
                    const std::string& err_path, const std::string& env_words) {
  const std::string cmd =
      env_words + "'" + PLUMBCTL_PATH + "' " + args + " >'" + out_path + "' 2>'" + err_path + "'";
  const int status = std::system(cmd.c_str());
  CliRun r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = read_file(out_path);
  r.err = read_file(err_path);
  return r;
}

std::pair<int, std::string> plumbctl(const TempDir& dir, const std::string& args) {
  const std::string out = dir / "ctl.out";
  const std::string cmd = "PLUMB_SOCKET='" + dir / "plumbd.sock" + "' '" +
                          std::string(PLUMBCTL_PATH) + "' " + args + " > '" + out + "' 2> '" +
                          dir / "ctl.err" + "'";
  const int st = std::system(cmd.c_str());
  return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, read_file(out)};
}

}  // namespace plumb::testing
