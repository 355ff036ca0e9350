// SPDX-License-Identifier: Apache-2.0
// plumbd entry point: the command line and its one-shot modes (--print-default-config,
// --check-config); the daemon itself runs in daemon/src/daemon_process.cpp (configuration,
// signals, systemd notifications and the watchdog around the Runtime).
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <string>

#include "plumb/config/config.hpp"
#include "plumb/daemon/logging.hpp"
#include "plumb/version.hpp"
#include "src/daemon_process.hpp"

namespace {

using plumb::daemon::kExitConfig;
using plumb::daemon::kExitOk;
using plumb::daemon::kExitUsage;

// --print-default-config: the embedded annotated example on stdout.
int print_default_config() {
  const auto text = plumb::config::embedded_default();
  std::fwrite(text.data(), 1, text.size(), stdout);
  return kExitOk;
}

// --check-config FILE: 0 valid, 1 invalid (every problem on stderr).
int check_config(const std::string& path) {
  auto cfg = plumb::config::load_file(path);
  if (!cfg) {
    plumb::daemon::log_config_errors(cfg.error());
    return kExitConfig;
  }
  for (const auto& w : plumb::config::device_warnings(*cfg)) spdlog::warn("{}", w);
  spdlog::info("{}: valid ({} levels, {} buses, {} sensors)", path, cfg->levels.size(),
               cfg->buses.size(), cfg->sensors.size());
  return kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"plumbd - tower tilt monitoring daemon"};
  plumb::daemon::ProcessOptions options;
  std::string check_path;
  bool print_default = false;
  app.add_option("-c,--config", options.config_path,
                 "configuration file (TOML); default: the embedded example configuration");
  app.add_option("--check-config", check_path,
                 "validate FILE and exit: 0 valid, 1 invalid (every problem on stderr)");
  app.add_flag("--print-default-config", print_default,
               "print the embedded annotated default configuration and exit");
  app.add_option("--socket", options.socket_path,
                 "socket path, overriding the configuration's socket.path");
  app.set_version_flag("--version", fmt::format("plumbd {}", plumb::kVersionLineSuffix),
                       "print the version and the commit it was built from, and exit");
  app.add_flag("--test-stall-on-usr2", options.stall_hook,
               "testing only: SIGUSR2 stops the scheduler's heartbeat to exercise the watchdog");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? kExitOk : kExitUsage;
  }

  plumb::daemon::setup_logging({"info", 60, 2});
  if (print_default) return print_default_config();
  if (!check_path.empty()) return check_config(check_path);
  return plumb::daemon::run_daemon(options);
}
