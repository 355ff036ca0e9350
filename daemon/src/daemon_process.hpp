// SPDX-License-Identifier: Apache-2.0
// plumbd's life after the command line (daemon/main.cpp): the configuration, signals
// (SIGTERM/SIGINT stop, SIGHUP reload), the SQLite heap bound, systemd notifications and the
// watchdog around the Runtime, its control socket, and the main loop's sources. Internal to
// plumb::daemon.
#pragma once

#include <string>

#include "plumb/config/config.hpp"
#include "plumb/result.hpp"

namespace plumb::daemon {

// plumbd's exit codes.
inline constexpr int kExitOk = 0;
inline constexpr int kExitConfig =
    1;  // invalid configuration (--check-config, start, never reload)
inline constexpr int kExitUsage = 2;
inline constexpr int kExitRuntime = 3;  // could not start (a bus the drivers reject)

// The configuration at path, or the embedded default when path is empty.
Result<config::Config, config::ConfigError> load_config(const std::string& path);
// Logs every problem of an invalid configuration.
void log_config_errors(const config::ConfigError& e);

struct ProcessOptions {
  std::string config_path;  // -c: empty = the embedded default
  std::string socket_path;  // --socket: overrides socket.path for the whole run
  bool stall_hook = false;  // --test-stall-on-usr2
};

// Runs plumbd until SIGTERM or SIGINT; returns its exit code.
int run_daemon(const ProcessOptions& options);

}  // namespace plumb::daemon
