// SPDX-License-Identifier: Apache-2.0
// The daemon command groups of plumbctl, one file each, that register_daemon (daemon_cmd.cpp)
// adds in the order `plumbctl --help` lists them. Each adds its subcommands with the shared
// options (daemon_call.hpp) and the footer of the daemon commands.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "daemon_call.hpp"

namespace CLI {
class App;
}

namespace plumbctl {

struct DaemonGroup {
  std::shared_ptr<DaemonArgs> args;  // one set of options: one command runs
  std::string footer;                // the exit codes
  int* exit_code = nullptr;
};

void add_status_commands(CLI::App& app, const DaemonGroup& g);  // status, sensors (status_cmd.cpp)
void add_reload_command(CLI::App& app, const DaemonGroup& g);   // reload (status_cmd.cpp)
void add_latest_command(CLI::App& app, const DaemonGroup& g);   // latest (samples_cmd.cpp)
// watch, history (samples_cmd.cpp)
void add_watch_history_commands(CLI::App& app, const DaemonGroup& g);
// tower [set-reference | history] (tower_cmd.cpp)
void add_tower_commands(CLI::App& app, const DaemonGroup& g);
void add_events_command(CLI::App& app, const DaemonGroup& g);  // events (events_cmd.cpp)
// calib show|history|apply|rollback (calib_daemon_cmd.cpp)
void add_calib_daemon_commands(CLI::App& calib, const DaemonGroup& g);
// calib reprocess-status (reprocess_cmd.cpp)
void add_reprocess_status_command(CLI::App& calib, const DaemonGroup& g);
// Polls calib.reprocess.status until the job is done or failed: a bar on a terminal, one
// JSON object per line otherwise (reprocess_cmd.cpp; calib apply follows its job with it).
int follow_reprocess(const DaemonArgs& c, std::int64_t job_id);
// calib session start|mark|stop|add|show|list (calib_session_cmd.cpp)
void add_calib_session_commands(CLI::App& calib, const DaemonGroup& g);

}  // namespace plumbctl
