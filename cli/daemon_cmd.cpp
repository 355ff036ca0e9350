// SPDX-License-Identifier: Apache-2.0
// plumbctl's daemon commands over plumbd's socket (docs/protocol.md): status, sensors,
// latest, tower (set-reference, history), watch, history, events, reload, and calib
// show|history|apply|rollback|session|reprocess-status. Each group is in its own file
// (daemon_commands.hpp); this one adds them in the order --help lists them.
//
// Tables for people (UTC with a Z, or --local: local time with its offset; time_args.hpp),
// --json for scripts (the daemon's "result", times as utc_ns and RFC 3339 UTC), --csv for
// history, latest, events and calib history (csv_out.hpp). Exit codes (commands.hpp): 0 ok,
// 2 usage or unknown sensor, 3 unreadable or rejected calibration file, 5 daemon not running
// or unavailable, 6 permission denied, 70 protocol violation.
#include <CLI/CLI.hpp>
#include <memory>

#include "commands.hpp"
#include "daemon_commands.hpp"

namespace plumbctl {

void register_daemon(CLI::App& app, int* exit_code) {
  DaemonGroup g;
  g.args = std::make_shared<DaemonArgs>();
  g.footer =
      "Talks to plumbd over its socket. Exit codes: 0 ok, 2 usage or unknown sensor, 3 "
      "unreadable or rejected calibration file, 5 plumbd not running or unavailable, 6 "
      "permission denied, 70 protocol error.";
  g.exit_code = exit_code;
  add_status_commands(app, g);
  add_latest_command(app, g);
  add_tower_commands(app, g);
  add_watch_history_commands(app, g);
  add_events_command(app, g);
  add_reload_command(app, g);

  // calib show|history|apply|rollback join `calib solve` (calib_cmd.cpp) in one group.
  CLI::App* cal = nullptr;
  try {
    cal = app.get_subcommand("calib");
  } catch (const CLI::OptionNotFound&) {
    cal = app.add_subcommand("calib", "inclinometer calibration");
    cal->require_subcommand(1);
  }
  add_calib_daemon_commands(*cal, g);
  add_calib_session_commands(*cal, g);
  add_reprocess_status_command(*cal, g);
}

}  // namespace plumbctl
