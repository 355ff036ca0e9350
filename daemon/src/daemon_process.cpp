// SPDX-License-Identifier: Apache-2.0
// plumbd's life after the command line (daemon_process.hpp): start, the main loop's sources,
// reloads, status reports and the orderly stop, each a named step of Process.
#include "daemon_process.hpp"

#include <fmt/format.h>
#include <signal.h>
#include <spdlog/spdlog.h>
#include <sqlite3.h>
#include <sys/signalfd.h>
#include <sys/timerfd.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstring>
#include <memory>
#include <optional>
#include <string>

#include "event_loop.hpp"
#include "plumb/daemon/clock_step.hpp"
#include "plumb/daemon/logging.hpp"
#include "plumb/daemon/notify.hpp"
#include "plumb/daemon/power_fail.hpp"
#include "plumb/daemon/runtime.hpp"
#include "plumb/daemon/uplink_host.hpp"
#include "plumb/time.hpp"
#include "socket_host.hpp"

namespace plumb::daemon {
namespace {

// SQLite heap bound for the whole daemon (docs/storage.md "Memory").
constexpr sqlite3_int64 kSqliteHeapLimitBytes = 2 * 1024 * 1024;

// The power-fail input's settings, to tell a reload that changes them (applied at restart).
std::string power_fail_settings(const config::Config& cfg) {
  return fmt::format("{}:{}:{}", cfg.storage.power_fail_chip, cfg.storage.power_fail_line,
                     cfg.storage.power_fail_rising ? "rising" : "falling");
}

// Signals are handled synchronously through a signalfd; they are blocked before any thread
// starts so that every thread inherits the mask. Returns the signalfd, or -1.
int block_signals() {
  sigset_t mask;
  sigemptyset(&mask);
  for (int s : {SIGTERM, SIGINT, SIGHUP, SIGUSR2}) sigaddset(&mask, s);
  pthread_sigmask(SIG_BLOCK, &mask, nullptr);
  return signalfd(-1, &mask, SFD_CLOEXEC | SFD_NONBLOCK);
}

// One running plumbd: the Runtime and everything its main loop serves.
class Process {
 public:
  Process(const ProcessOptions& options, Notifier& notifier, Runtime& runtime, int sfd,
          std::int64_t started_utc_ns)
      : options_(options),
        notifier_(notifier),
        runtime_(runtime),
        sfd_(sfd),
        socket_(runtime, options.socket_path, started_utc_ns) {}
  Process(const Process&) = delete;
  Process& operator=(const Process&) = delete;

  // Adds every source to the loop; false (logged) when the loop cannot be made.
  bool start();
  void run();
  void stop();

 private:
  void add_signals();
  void add_watchdog_timer();
  void watch_server();
  void add_clock_watch();
  void add_power_fail();
  void note_clock_step();
  void reload();
  void report();

  const ProcessOptions& options_;
  Notifier& notifier_;
  Runtime& runtime_;
  int sfd_;
  SocketHost socket_;
  EventLoop loop_;
  bool running_ = true;
  // Reload requests (SIGHUP, the socket's reload method) only set this count; the loop runs
  // one reload for all that arrived since the last one, and requests that arrive during a
  // reload make exactly one more (issue 17 item 8: a storm of SIGHUPs is coalesced).
  int reloads_wanted_ = 0;
  bool tick_ = false;
  int tfd_ = -1;
  int server_fd_ = -1;
  std::optional<ClockStepWatch> clock_watch_;  // made in start(), in this order
  std::unique_ptr<PowerFailWatch> power_watch_;
  std::optional<UplinkHost> uplink_;
  std::string last_status_;
  std::int64_t last_status_ns_ = 0;
};

bool Process::start() {
  socket_.start();
  notifier_.status(runtime_.health().summary());
  notifier_.ready();
  if (!loop_.ok()) {
    spdlog::critical("epoll_create1: {}", std::strerror(errno));
    return false;
  }
  add_signals();
  add_watchdog_timer();
  watch_server();
  add_clock_watch();
  add_power_fail();
  // The MQTT uplink ([uplink], docs/uplink.md): its timer and broker socket sit in one epoll
  // fd of this loop; nothing at all without the section.
  uplink_.emplace(runtime_);
  loop_.add(uplink_->fd(), [] {});  // served after every wake-up below
  return true;
}

void Process::add_signals() {
  loop_.add(sfd_, [this] {
    signalfd_siginfo si{};
    while (read(sfd_, &si, sizeof(si)) == static_cast<ssize_t>(sizeof(si))) {
      if (si.ssi_signo == SIGTERM || si.ssi_signo == SIGINT) {
        spdlog::info("signal {}: stopping", si.ssi_signo == SIGTERM ? "TERM" : "INT");
        running_ = false;
      } else if (si.ssi_signo == SIGHUP) {
        ++reloads_wanted_;
      } else if (si.ssi_signo == SIGUSR2 && options_.stall_hook) {
        spdlog::warn("test hook: stalling the scheduler heartbeat");
        runtime_.stall_for_test();
      }
    }
  });
}

// The only timer: the watchdog at half its interval (sd_watchdog_enabled(3)), at most 5 s,
// which also refreshes STATUS=; under systemd without a watchdog STATUS= every 10 s, and
// outside systemd nothing wakes the loop but signals and clients.
void Process::add_watchdog_timer() {
  const std::int64_t tick_ns =
      notifier_.watchdog_interval_ns() > 0
          ? std::min<std::int64_t>(notifier_.watchdog_interval_ns() / 2, 5 * plumb::kNsPerS)
          : 10 * plumb::kNsPerS;
  tfd_ = notifier_.enabled() ? timerfd_create(CLOCK_MONOTONIC, TFD_CLOEXEC | TFD_NONBLOCK) : -1;
  if (tfd_ < 0) return;
  const timespec period{static_cast<time_t>(tick_ns / plumb::kNsPerS),
                        static_cast<long>(tick_ns % plumb::kNsPerS)};
  const itimerspec its{period, period};
  timerfd_settime(tfd_, 0, &its, nullptr);
  loop_.add(tfd_, [this] {
    std::uint64_t expirations = 0;
    if (read(tfd_, &expirations, sizeof expirations) > 0) tick_ = true;
  });
}

void Process::watch_server() {
  if (server_fd_ >= 0) loop_.remove(server_fd_);
  server_fd_ = socket_.server() ? socket_.server()->fd() : -1;
  if (server_fd_ >= 0) loop_.add(server_fd_, [] {});  // served after every wake-up below
}

// Wall-clock steps become events (docs/storage.md "Clock steps"): the watch's
// CLOCK_REALTIME timerfd (TFD_TIMER_CANCEL_ON_SET) wakes the loop when the clock is set, and
// check() also compares realtime - monotonic on every other wake-up.
void Process::add_clock_watch() {
  clock_watch_.emplace();
  if (clock_watch_->fd() >= 0) loop_.add(clock_watch_->fd(), [] {});  // check() reads it
}

void Process::note_clock_step() {
  if (auto step = clock_watch_->check()) {
    spdlog::warn("{}", describe(*step));
    runtime_.writer().enqueue(clock_step_event(*step));
  }
}

// The power-fail input ([storage] power_fail_chip, docs/storage.md §3): its line's event fd
// is one more source of this loop; on the asserting edge the writer commits and syncs at
// once. Opened once: a reload that changes it is applied at the next start.
void Process::add_power_fail() {
  auto input = open_power_fail_input(runtime_.config());
  if (!input) return;
  power_watch_ = std::make_unique<PowerFailWatch>(
      std::move(input),
      [this](bool asserted, const std::string& detail) { runtime_.power_fail(asserted, detail); });
  const int pfd = power_watch_->fd();
  loop_.add(pfd, [this, pfd] {
    if (!power_watch_->on_ready()) loop_.remove(pfd);
  });
  power_watch_->start();
}

void Process::reload() {
  notifier_.reloading();
  const std::string power_fail_before = power_fail_settings(runtime_.config());
  const std::string& config_path = options_.config_path;
  auto next = load_config(config_path);
  // The outcome answers `plumbctl reload`, is shown by status and, refused, stored.
  ReloadOutcome outcome{plumb::utc_ns(), true, runtime_.config().source, {}, {}};
  if (!next) {
    spdlog::error("reload refused: {} is invalid; the running configuration stays",
                  config_path.empty() ? "the embedded default" : config_path);
    log_config_errors(next.error());
    outcome = refused_reload(outcome.config, next.error(), outcome.utc_ns);
    runtime_.writer().enqueue(refused_reload_event(outcome));
  } else if (auto s = runtime_.reload(std::move(*next)); !s) {
    spdlog::error("reload: {}", s.error().message);
    outcome.problem = s.error().message;
  } else {
    spdlog::info("configuration reloaded");
  }
  runtime_.note_reload(outcome);
  if (auto* server = socket_.server()) server->reload_done(outcome);  // before a move
  if (outcome.applied) socket_.follow_reload();
  if (power_fail_settings(runtime_.config()) != power_fail_before) {
    spdlog::warn("storage.power_fail_*: a changed power-fail input applies at restart");
  }
  notifier_.ready();
}

void Process::report() {
  const auto h = runtime_.health();
  if (h.scheduler_alive && h.writer_alive) notifier_.watchdog();
  const std::string status = h.summary();
  const std::int64_t t = plumb::monotonic_ns();
  if (status != last_status_ || t - last_status_ns_ > 10 * plumb::kNsPerS) {
    notifier_.status(status);
    last_status_ = status;
    last_status_ns_ = t;
  }
}

void Process::run() {
  while (running_) {
    SocketServer* server = socket_.server();
    loop_.run_once(server ? server->timeout_ms() : -1);
    note_clock_step();
    uplink_->service();
    if (server) {
      server->service();
      if (server->take_reload_request()) ++reloads_wanted_;
    }
    if (reloads_wanted_ > 0 && running_) {
      if (reloads_wanted_ > 1)
        spdlog::info("{} reload requests arrived together: one reload", reloads_wanted_);
      reloads_wanted_ = 0;
      reload();
      watch_server();  // a changed socket.path has a new server
      uplink_->reconfigure();
      tick_ = true;
    }
    if (tick_) {
      tick_ = false;
      report();
    }
  }
}

void Process::stop() {
  if (tfd_ >= 0) close(tfd_);
  notifier_.stopping();
  socket_.close();  // no client is answered from a stopping runtime
  uplink_->stop();  // "offline" and the cursors go out before the writer's last commit
  runtime_.stop();
}

}  // namespace

Result<config::Config, config::ConfigError> load_config(const std::string& path) {
  if (path.empty()) return config::parse(config::embedded_default(), "<embedded default>");
  return config::load_file(path);
}

void log_config_errors(const config::ConfigError& e) {
  for (const auto& p : e.problems) spdlog::error("{}", p);
}

int run_daemon(const ProcessOptions& options) {
  // The daemon's start, as status reports it: before the first poll, so that no stored
  // sample of this run is older than the start the daemon reports.
  const std::int64_t started_utc_ns = plumb::utc_ns();
  auto cfg = load_config(options.config_path);
  if (!cfg) {
    log_config_errors(cfg.error());
    return kExitConfig;
  }
  setup_logging({cfg->logging.level, cfg->logging.repeat_suppress_s, 2});
  const int sfd = block_signals();
  if (sfd < 0) {
    spdlog::critical("signalfd: {}", std::strerror(errno));
    return kExitRuntime;
  }
  // One bound on SQLite's heap for all connections together (docs/storage.md "Memory"):
  // past it SQLite recycles page-cache pages instead of allocating more (sqlite.org,
  // "sqlite3_soft_heap_limit64"; enforced on page-cache allocations since SQLite 3.7.3).
  // Each connection's own cache_size (1 MiB) would allow about 5 MiB in all.
  sqlite3_soft_heap_limit64(kSqliteHeapLimitBytes);

  Notifier notifier;
  spdlog::info("starting: tower {}, {} sensors on {} buses, configuration {}", cfg->tower.id,
               cfg->sensors.size(), cfg->buses.size(), cfg->source);
  auto rt = Runtime::start(std::move(*cfg));
  if (!rt) {
    spdlog::critical("cannot start: {}", rt.error().message);
    notifier.status(fmt::format("cannot start: {}", rt.error().message));
    return kExitRuntime;
  }
  Process process(options, notifier, **rt, sfd, started_utc_ns);
  if (!process.start()) return kExitRuntime;
  process.run();
  process.stop();
  close(sfd);
  return kExitOk;
}

}  // namespace plumb::daemon
