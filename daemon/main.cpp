// SPDX-License-Identifier: Apache-2.0
// plumbd entry point: configuration, signals (SIGTERM/SIGINT stop, SIGHUP reload), systemd
// notifications and the watchdog around the Runtime.
#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <signal.h>
#include <sqlite3.h>
#include <spdlog/spdlog.h>
#include <sys/epoll.h>
#include <sys/signalfd.h>
#include <sys/timerfd.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <functional>
#include <map>
#include <memory>
#include <string>

#include "plumb/config/config.hpp"
#include "plumb/daemon/clock_step.hpp"
#include "plumb/daemon/logging.hpp"
#include "plumb/daemon/notify.hpp"
#include "plumb/daemon/power_fail.hpp"
#include "plumb/daemon/runtime.hpp"
#include "plumb/daemon/socket_server.hpp"
#include "plumb/daemon/uplink_host.hpp"
#include "plumb/time.hpp"
#include "plumb/version.hpp"

namespace {

// SQLite heap bound for the whole daemon (docs/storage.md "Memory").
constexpr sqlite3_int64 kSqliteHeapLimitBytes = 2 * 1024 * 1024;

constexpr int kExitOk = 0;
constexpr int kExitConfig = 1;  // invalid configuration (--check-config, start, never reload)
constexpr int kExitUsage = 2;
constexpr int kExitRuntime = 3;  // could not start (a bus the drivers reject)

plumb::Result<plumb::config::Config, plumb::config::ConfigError> load(const std::string& path) {
  if (path.empty()) {
    return plumb::config::parse(plumb::config::embedded_default(), "<embedded default>");
  }
  return plumb::config::load_file(path);
}

void log_config_errors(const plumb::config::ConfigError& e) {
  for (const auto& p : e.problems) spdlog::error("{}", p);
}

// The socket settings of a configuration; --socket PATH overrides its path for the whole run.
plumb::daemon::SocketServerOptions socket_options(const plumb::config::Config& cfg,
                                                  const std::string& path_override) {
  plumb::daemon::SocketServerOptions so;
  so.path = path_override.empty() ? cfg.socket.path : path_override;
  so.mode = cfg.socket.mode;
  so.read_group = cfg.socket.read_group;
  so.admin_group = cfg.socket.admin_group;
  so.max_clients = static_cast<std::size_t>(cfg.socket.max_clients);
  so.reserved_admin_clients = static_cast<std::size_t>(cfg.socket.reserved_admin_clients);
  so.max_clients_per_uid = static_cast<std::size_t>(cfg.socket.max_clients_per_uid);
  so.idle_timeout_ms = cfg.socket.idle_timeout_s * plumb::kNsPerS / plumb::kNsPerMs;
  return so;
}

// The power-fail input's settings, to tell a reload that changes them (applied at restart).
std::string power_fail_settings(const plumb::config::Config& cfg) {
  return fmt::format("{}:{}:{}", cfg.storage.power_fail_chip, cfg.storage.power_fail_line,
                     cfg.storage.power_fail_rising ? "rising" : "falling");
}

// The main loop: one epoll set, each source an fd with its handler; the thread sleeps until
// one is ready (no periodic wake-up unless a timer is added: the watchdog's). To add a source
// (say a CLOCK_REALTIME timerfd with TFD_TIMER_CANCEL_ON_SET for clock steps), open the fd
// and call loop.add(fd, handler) before the loop runs; the handler reads its fd (epoll is
// level-triggered) and may set flags that the loop body acts on after run_once().
class EventLoop {
 public:
  EventLoop() : ep_(epoll_create1(EPOLL_CLOEXEC)) {}
  ~EventLoop() {
    if (ep_ >= 0) close(ep_);
  }
  EventLoop(const EventLoop&) = delete;
  EventLoop& operator=(const EventLoop&) = delete;
  [[nodiscard]] bool ok() const noexcept { return ep_ >= 0; }

  bool add(int fd, std::function<void()> on_ready) {
    epoll_event ev{};
    ev.events = EPOLLIN;
    ev.data.fd = fd;
    if (epoll_ctl(ep_, EPOLL_CTL_ADD, fd, &ev) != 0) return false;
    handlers_[fd] = std::move(on_ready);
    return true;
  }
  void remove(int fd) {
    if (handlers_.erase(fd) > 0) (void)epoll_ctl(ep_, EPOLL_CTL_DEL, fd, nullptr);
  }
  // Waits up to timeout_ms (-1: until a source is ready), then runs the ready handlers.
  // Returns the number of ready sources (0: timed out).
  int run_once(int timeout_ms) {
    epoll_event evs[8];
    const int n = epoll_wait(ep_, evs, 8, timeout_ms);
    if (n < 0) return errno == EINTR ? 0 : -1;
    for (int i = 0; i < n; ++i) {
      // A handler may have removed a later fd (a socket moved by a reload): look it up.
      if (auto it = handlers_.find(evs[i].data.fd); it != handlers_.end()) {
        auto handler = it->second;  // a handler may remove itself
        handler();
      }
    }
    return n;
  }

 private:
  int ep_;
  std::map<int, std::function<void()>> handlers_;
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"plumbd - tower tilt monitoring daemon"};
  std::string config_path;
  std::string check_path;
  bool print_default = false;
  bool stall_hook = false;
  std::string socket_path;
  app.add_option("-c,--config", config_path,
                 "configuration file (TOML); default: the embedded example configuration");
  app.add_option("--check-config", check_path,
                 "validate FILE and exit: 0 valid, 1 invalid (every problem on stderr)");
  app.add_flag("--print-default-config", print_default,
               "print the embedded annotated default configuration and exit");
  app.add_option("--socket", socket_path,
                 "socket path, overriding the configuration's socket.path");
  app.set_version_flag("--version", fmt::format("plumbd {}", plumb::kVersionLineSuffix),
                       "print the version and the commit it was built from, and exit");
  app.add_flag("--test-stall-on-usr2", stall_hook,
               "testing only: SIGUSR2 stops the scheduler's heartbeat to exercise the watchdog");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? kExitOk : kExitUsage;
  }

  plumb::daemon::setup_logging({"info", 60, 2});
  if (print_default) {
    const auto text = plumb::config::embedded_default();
    std::fwrite(text.data(), 1, text.size(), stdout);
    return kExitOk;
  }
  if (!check_path.empty()) {
    auto cfg = plumb::config::load_file(check_path);
    if (!cfg) {
      log_config_errors(cfg.error());
      return kExitConfig;
    }
    for (const auto& w : plumb::config::device_warnings(*cfg)) spdlog::warn("{}", w);
    spdlog::info("{}: valid ({} levels, {} buses, {} sensors)", check_path, cfg->levels.size(),
                 cfg->buses.size(), cfg->sensors.size());
    return kExitOk;
  }

  auto cfg = load(config_path);
  if (!cfg) {
    log_config_errors(cfg.error());
    return kExitConfig;
  }
  plumb::daemon::setup_logging({cfg->logging.level, cfg->logging.repeat_suppress_s, 2});

  // Signals are handled synchronously through a signalfd; block them before any thread
  // starts so that every thread inherits the mask.
  sigset_t mask;
  sigemptyset(&mask);
  for (int s : {SIGTERM, SIGINT, SIGHUP, SIGUSR2}) sigaddset(&mask, s);
  pthread_sigmask(SIG_BLOCK, &mask, nullptr);
  const int sfd = signalfd(-1, &mask, SFD_CLOEXEC | SFD_NONBLOCK);
  if (sfd < 0) {
    spdlog::critical("signalfd: {}", std::strerror(errno));
    return kExitRuntime;
  }

  // One bound on SQLite's heap for all connections together (docs/storage.md "Memory"):
  // past it SQLite recycles page-cache pages instead of allocating more (sqlite.org,
  // "sqlite3_soft_heap_limit64"; enforced on page-cache allocations since SQLite 3.7.3).
  // Each connection's own cache_size (1 MiB) would allow about 5 MiB in all.
  sqlite3_soft_heap_limit64(kSqliteHeapLimitBytes);

  plumb::daemon::Notifier notifier;
  spdlog::info("starting: tower {}, {} sensors on {} buses, configuration {}", cfg->tower.id,
               cfg->sensors.size(), cfg->buses.size(), cfg->source);
  auto rt = plumb::daemon::Runtime::start(std::move(*cfg));
  if (!rt) {
    spdlog::critical("cannot start: {}", rt.error().message);
    notifier.status(fmt::format("cannot start: {}", rt.error().message));
    return kExitRuntime;
  }
  auto& runtime = **rt;
  plumb::daemon::SocketServerOptions so = socket_options(runtime.config(), socket_path);
  std::unique_ptr<plumb::daemon::SocketServer> server;
  if (auto started = plumb::daemon::SocketServer::start(runtime, so)) {
    server = std::move(*started);
  } else {
    // Polling and logging go on without the socket; plumbctl says the daemon is unreachable.
    spdlog::error("socket: {}; plumbctl cannot reach this daemon", started.error().message);
  }
  // A reload applies a changed socket.path (storage.path: Runtime::reload): the new socket
  // is bound first and only then the old one closed, so a path that cannot be bound leaves
  // the daemon reachable where it was. Clients of the old socket are disconnected.
  auto move_socket = [&] {
    const auto next = socket_options(runtime.config(), socket_path);
    if (next.path == so.path && server) {
      if (next.mode != so.mode || next.read_group != so.read_group ||
          next.max_clients != so.max_clients ||
          next.reserved_admin_clients != so.reserved_admin_clients ||
          next.max_clients_per_uid != so.max_clients_per_uid ||
          next.idle_timeout_ms != so.idle_timeout_ms) {
        spdlog::warn("socket {}: mode, read group and connection limit changes apply when the "
                     "socket path changes or at restart",
                     so.path);
      }
      server->refresh_groups();
      return;
    }
    auto started = plumb::daemon::SocketServer::start(runtime, next);
    if (!started) {
      spdlog::error("socket: cannot move to {} ({}); staying on {}", next.path,
                    started.error().message, server ? so.path : std::string("no socket"));
      if (server) server->refresh_groups();
      return;
    }
    spdlog::info("socket: moved from {} to {}", server ? so.path : std::string("no socket"),
                 next.path);
    server = std::move(*started);  // the old server closes its clients and removes its file
    so = next;
  };
  auto reload = [&] {
    notifier.reloading();
    const std::string power_fail_before = power_fail_settings(runtime.config());
    auto next = load(config_path);
    // The outcome answers `plumbctl reload`, is shown by status and, refused, stored.
    plumb::daemon::ReloadOutcome outcome{plumb::utc_ns(), true, runtime.config().source, {}, {}};
    if (!next) {
      spdlog::error("reload refused: {} is invalid; the running configuration stays",
                    config_path.empty() ? "the embedded default" : config_path);
      log_config_errors(next.error());
      outcome = plumb::daemon::refused_reload(outcome.config, next.error(), outcome.utc_ns);
      runtime.writer().enqueue(plumb::daemon::refused_reload_event(outcome));
    } else if (auto s = runtime.reload(std::move(*next)); !s) {
      spdlog::error("reload: {}", s.error().message);
      outcome.problem = s.error().message;
    } else {
      spdlog::info("configuration reloaded");
    }
    runtime.note_reload(outcome);
    if (server) server->reload_done(outcome);  // before a moved socket replaces it
    if (outcome.applied) move_socket();
    if (power_fail_settings(runtime.config()) != power_fail_before) {
      spdlog::warn("storage.power_fail_*: a changed power-fail input applies at restart");
    }
    notifier.ready();
  };
  notifier.status(runtime.health().summary());
  notifier.ready();

  EventLoop loop;
  if (!loop.ok()) {
    spdlog::critical("epoll_create1: {}", std::strerror(errno));
    return kExitRuntime;
  }
  int exit_code = kExitOk;
  bool running = true;
  // Reload requests (SIGHUP, the socket's reload method) only set this flag; the loop runs
  // one reload for all that arrived since the last one, and requests that arrive during a
  // reload make exactly one more (issue 17 item 8: a storm of SIGHUPs is coalesced).
  int reloads_wanted = 0;
  bool tick = false;
  loop.add(sfd, [&] {
    signalfd_siginfo si{};
    while (read(sfd, &si, sizeof(si)) == static_cast<ssize_t>(sizeof(si))) {
      if (si.ssi_signo == SIGTERM || si.ssi_signo == SIGINT) {
        spdlog::info("signal {}: stopping", si.ssi_signo == SIGTERM ? "TERM" : "INT");
        running = false;
      } else if (si.ssi_signo == SIGHUP) {
        ++reloads_wanted;
      } else if (si.ssi_signo == SIGUSR2 && stall_hook) {
        spdlog::warn("test hook: stalling the scheduler heartbeat");
        runtime.stall_for_test();
      }
    }
  });

  // The only timer: the watchdog at half its interval (sd_watchdog_enabled(3)), at most 5 s,
  // which also refreshes STATUS=; under systemd without a watchdog STATUS= every 10 s, and
  // outside systemd nothing wakes the loop but signals and clients.
  const std::int64_t tick_ns =
      notifier.watchdog_interval_ns() > 0
          ? std::min<std::int64_t>(notifier.watchdog_interval_ns() / 2, 5 * plumb::kNsPerS)
          : 10 * plumb::kNsPerS;
  const int tfd =
      notifier.enabled() ? timerfd_create(CLOCK_MONOTONIC, TFD_CLOEXEC | TFD_NONBLOCK) : -1;
  if (tfd >= 0) {
    const timespec period{static_cast<time_t>(tick_ns / plumb::kNsPerS),
                          static_cast<long>(tick_ns % plumb::kNsPerS)};
    const itimerspec its{period, period};
    timerfd_settime(tfd, 0, &its, nullptr);
    loop.add(tfd, [&] {
      std::uint64_t expirations = 0;
      if (read(tfd, &expirations, sizeof expirations) > 0) tick = true;
    });
  }
  int server_fd = -1;
  const auto watch_server = [&] {
    if (server_fd >= 0) loop.remove(server_fd);
    server_fd = server ? server->fd() : -1;
    if (server_fd >= 0) loop.add(server_fd, [] {});  // served after every wake-up below
  };
  watch_server();

  // Wall-clock steps become events (docs/storage.md "Clock steps"): the watch's
  // CLOCK_REALTIME timerfd (TFD_TIMER_CANCEL_ON_SET) wakes the loop when the clock is set, and
  // check() also compares realtime - monotonic on every other wake-up.
  plumb::daemon::ClockStepWatch clock_watch;
  if (clock_watch.fd() >= 0) loop.add(clock_watch.fd(), [] {});  // check() reads it
  const auto note_clock_step = [&] {
    if (auto step = clock_watch.check()) {
      spdlog::warn("{}", plumb::daemon::describe(*step));
      runtime.writer().enqueue(plumb::daemon::clock_step_event(*step));
    }
  };

  // The power-fail input ([storage] power_fail_chip, docs/storage.md §3): its line's event fd
  // is one more source of this loop; on the asserting edge the writer commits and syncs at
  // once. Opened once: a reload that changes it is applied at the next start.
  std::unique_ptr<plumb::daemon::PowerFailWatch> power_watch;
  if (auto input = plumb::daemon::open_power_fail_input(runtime.config())) {
    power_watch = std::make_unique<plumb::daemon::PowerFailWatch>(
        std::move(input),
        [&](bool asserted, const std::string& detail) { runtime.power_fail(asserted, detail); });
    const int pfd = power_watch->fd();
    loop.add(pfd, [&, pfd] {
      if (!power_watch->on_ready()) loop.remove(pfd);
    });
    power_watch->start();
  }

  // The MQTT uplink ([uplink], docs/uplink.md): its timer and broker socket sit in one epoll
  // fd of this loop; nothing at all without the section.
  plumb::daemon::UplinkHost uplink(runtime);
  loop.add(uplink.fd(), [] {});  // served after every wake-up below

  std::string last_status;
  std::int64_t last_status_ns = 0;
  const auto report = [&] {
    const auto h = runtime.health();
    if (h.scheduler_alive && h.writer_alive) notifier.watchdog();
    const std::string status = h.summary();
    const std::int64_t t = plumb::monotonic_ns();
    if (status != last_status || t - last_status_ns > 10 * plumb::kNsPerS) {
      notifier.status(status);
      last_status = status;
      last_status_ns = t;
    }
  };
  while (running) {
    loop.run_once(server ? server->timeout_ms() : -1);
    note_clock_step();
    uplink.service();
    if (server) {
      server->service();
      if (server->take_reload_request()) ++reloads_wanted;
    }
    if (reloads_wanted > 0 && running) {
      if (reloads_wanted > 1)
        spdlog::info("{} reload requests arrived together: one reload", reloads_wanted);
      reloads_wanted = 0;
      reload();
      watch_server();  // a changed socket.path has a new server
      uplink.reconfigure();
      tick = true;
    }
    if (tick) {
      tick = false;
      report();
    }
  }
  if (tfd >= 0) close(tfd);
  notifier.stopping();
  server.reset();  // no client is answered from a stopping runtime
  uplink.stop();   // "offline" and the cursors go out before the writer's last commit
  runtime.stop();
  close(sfd);
  return exit_code;
}
