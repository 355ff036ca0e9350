// SPDX-License-Identifier: Apache-2.0
// plumbctl command groups: each registers its subcommands on the root CLI11 app.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "plumb/model/calibration.hpp"
#include "plumb/model/geometry.hpp"
#include "plumb/result.hpp"

namespace CLI {
class App;
}

namespace plumbctl {

// Exit codes scripts can rely on (documented in docs/plumbctl.md).
enum ExitCode : int {
  kExitOk = 0,
  kExitUsage = 2,        // bad command line (CLI11 also uses 2 for parse errors... see main)
  kExitInput = 3,        // malformed or unreadable input file
  kExitCompute = 4,      // input well-formed but the computation cannot give an answer
  kExitUnavailable = 5,  // device or daemon not reachable, port held by another process
  kExitPermission = 6,   // permission denied
  kExitInternal = 70,    // a bug
};

// Each group adds its subcommands; the callback stores the exit code in *exit_code.
void register_geodesy(CLI::App& app, int* exit_code);
void register_calib(CLI::App& app, int* exit_code);  // calib_cmd.cpp
void register_probe(CLI::App& app, int* exit_code);  // probe_cmd.cpp (needs plumb::drivers)
// daemon_cmd.cpp: status, sensors, ... and calib show|history|apply|rollback|session|
// reprocess-status (after register_calib, onto its group; daemon_commands.hpp).
void register_daemon(CLI::App& app, int* exit_code);
// alarms_cmd.cpp: plumbctl alarms [ack] (docs/alarms.md).
void register_alarms(CLI::App& app, int* exit_code);
// status's line counting the alarms, when any are configured (docs/alarms.md "plumbctl");
// their share of the exit code is status_verdict's (status_exit.hpp).
void print_alarm_counts(const nlohmann::ordered_json& status);
void register_export(CLI::App& app, int* exit_code);  // export_cmd.cpp: plumbctl export
// A prism layout CSV `prism,n_m,e_m,u_m` (geodesy_cmd.cpp; errors name FILE:LINE:COL).
plumb::Result<std::vector<plumb::model::LayoutPoint>> load_layout_file(const std::string& path);
// calib_cmd.cpp: the sessions CSV that `calib solve FILE` reads (errors name FILE:LINE:COL),
// and the `pairs` of a calib.solve reply (docs/protocol.md) as the same rows.
plumb::Result<std::vector<plumb::model::CalibrationSession>> load_calibration_sessions(
    const std::string& path);
std::vector<plumb::model::CalibrationSession> sessions_from_pairs(
    const nlohmann::ordered_json& pairs);
// plot_cmd.cpp: plot history|tower|calib (docs/plots.md).
void register_plot(CLI::App& app, int* exit_code);
// One request to plumbd: daemon_call (daemon_call.hpp).

}  // namespace plumbctl
