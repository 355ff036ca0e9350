// SPDX-License-Identifier: Apache-2.0
// The on_alarm hook's worker: a bounded queue and posix_spawn with a timeout (alarm_hook.hpp,
// docs/alarms.md "Hook").
#include "alarm_hook.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <pthread.h>
#include <signal.h>
#include <spawn.h>
#include <spdlog/spdlog.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <thread>

extern char** environ;

namespace plumb::daemon {
namespace {
constexpr const char* kPrefix = "PLUMB_ALARM_";
}

AlarmHook::AlarmHook(alarms::HookSettings settings,
                     std::function<void(const std::string&, const std::string&)> report)
    : settings_(std::move(settings)), report_(std::move(report)) {
  thread_ = std::thread([this] { run_loop(); });
}

AlarmHook::~AlarmHook() { stop(); }

void AlarmHook::stop() {
  {
    std::lock_guard lk(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void AlarmHook::push(HookRun run) {
  std::string dropped;
  {
    std::lock_guard lk(mu_);
    if (stop_) return;
    if (queue_.size() >= static_cast<std::size_t>(std::max<std::int64_t>(1, settings_.queue))) {
      dropped = queue_.front().alarm_id;
      queue_.pop_front();
    }
    queue_.push_back(std::move(run));
  }
  cv_.notify_all();
  if (!dropped.empty()) {
    report_(dropped, fmt::format("on_alarm queue full ({} runs waiting): the oldest run, for "
                                 "alarm {}, was dropped",
                                 settings_.queue, dropped));
  }
}

bool AlarmHook::idle_within(std::int64_t timeout_ms) {
  std::unique_lock lk(mu_);
  return cv_.wait_for(lk, std::chrono::milliseconds(timeout_ms),
                      [&] { return queue_.empty() && !running_; });
}

void AlarmHook::run_loop() {
  pthread_setname_np(pthread_self(), "alarm-hook");
  std::unique_lock lk(mu_);
  for (;;) {
    cv_.wait(lk, [&] { return stop_ || !queue_.empty(); });
    if (queue_.empty()) return;  // stopping, nothing left
    if (stop_) {
      // Stopping: runs not started are not started now (the daemon is going away).
      spdlog::warn("on_alarm: {} runs not started (daemon stopping)", queue_.size());
      queue_.clear();
      cv_.notify_all();
      return;
    }
    HookRun run = std::move(queue_.front());
    queue_.pop_front();
    running_ = true;
    lk.unlock();
    const std::string problem = run_one(run);
    if (!problem.empty()) report_(run.alarm_id, problem);
    lk.lock();
    running_ = false;
    cv_.notify_all();
  }
}

std::string AlarmHook::run_one(const HookRun& run) {
  // The daemon's environment without PLUMB_ALARM_* (never stale values), then this alarm's.
  std::vector<std::string> env;
  for (char** e = environ; e != nullptr && *e != nullptr; ++e) {
    if (std::strncmp(*e, kPrefix, std::strlen(kPrefix)) != 0) env.emplace_back(*e);
  }
  for (const auto& [k, v] : run.env) env.push_back(fmt::format("{}={}", k, v));
  std::vector<char*> envp;
  envp.reserve(env.size() + 1);
  for (auto& s : env) envp.push_back(s.data());
  envp.push_back(nullptr);
  std::string path = settings_.command;
  char* argv[] = {path.data(), nullptr};

  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  // The daemon blocks its signals (main.cpp, signalfd); the program gets a clean mask, and
  // its own process group so that a timeout kills what it started too.
  sigset_t none;
  sigemptyset(&none);
  posix_spawnattr_setsigmask(&attr, &none);
  posix_spawnattr_setpgroup(&attr, 0);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETPGROUP);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, path.c_str(), &fa, &attr, argv, envp.data());
  posix_spawn_file_actions_destroy(&fa);
  posix_spawnattr_destroy(&attr);
  if (rc != 0) {
    return fmt::format("on_alarm {} could not be started: {}", path, std::strerror(rc));
  }
  const auto deadline =
      std::chrono::steady_clock::now() +
      std::chrono::milliseconds(static_cast<std::int64_t>(settings_.timeout_s * 1000));
  int status = 0;
  auto pause = std::chrono::milliseconds(1);
  for (;;) {
    const pid_t w = waitpid(pid, &status, WNOHANG);
    if (w == pid) break;
    if (w < 0 && errno != EINTR) {
      return fmt::format("on_alarm {}: waitpid: {}", path, std::strerror(errno));
    }
    if (std::chrono::steady_clock::now() >= deadline) {
      kill(-pid, SIGKILL);
      kill(pid, SIGKILL);
      (void)waitpid(pid, &status, 0);
      return fmt::format("on_alarm {} for alarm {} timed out after {} s and was killed", path,
                         run.alarm_id, settings_.timeout_s);
    }
    // Polled with a growing pause (1 ms to 50 ms): a run is short, and the worker is its own.
    std::this_thread::sleep_for(pause);
    pause = std::min(pause * 2, std::chrono::milliseconds(50));
  }
  if (WIFEXITED(status) && WEXITSTATUS(status) == 0) {
    spdlog::info("on_alarm {} for alarm {}: done", path, run.alarm_id);
    return {};
  }
  if (WIFEXITED(status)) {
    return fmt::format("on_alarm {} for alarm {} exited with status {}", path, run.alarm_id,
                       WEXITSTATUS(status));
  }
  return fmt::format("on_alarm {} for alarm {} ended by signal {}", path, run.alarm_id,
                     WIFSIGNALED(status) ? WTERMSIG(status) : 0);
}

}  // namespace plumb::daemon
