// SPDX-License-Identifier: Apache-2.0
// plumbctl status, sensors and reload: plumbd's health, its sensors, and a configuration
// reload (docs/protocol.md "status", "sensors", "reload").
#include <fmt/format.h>
#include <fmt/ranges.h>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "commands.hpp"
#include "daemon_call.hpp"
#include "daemon_commands.hpp"
#include "daemon_notes.hpp"
#include "status_exit.hpp"
#include "time_args.hpp"

namespace plumbctl {
namespace {

using json = nlohmann::ordered_json;
using plumb::protocol::Method;

int run_status(const DaemonArgs& c) {
  json r;
  if (int e = call_daemon(c, Method::status, json::object(), &r); e != 0) return e;
  // Nagios-style (status_exit.hpp): 0 ok, 1 degraded or a warning, 2 faulted, storage or alarm.
  const StatusVerdict verdict = status_verdict(r);
  if (c.json) {
    print_json(r);
    return verdict.exit_code;
  }
  const auto& d = r["daemon"];
  const auto& h = r["health"];
  fmt::print("plumbd pid {}, protocol {}, up since {}, tower {}\n", d.value("pid", 0),
             d.value("protocol", 0), local_of(d["started_utc_ns"]), r.value("tower", ""));
  fmt::print("configuration {}\n", d.value("config", ""));
  fmt::print("version {} (commit {})\n", d.value("version", "?"), d.value("commit", "?"));
  fmt::print("{}\n", h.value("summary", ""));
  if (!h.value("clock_synchronised", true)) {
    fmt::print(
        "clock UNSYNCHRONISED since {}: the kernel reports the wall clock not "
        "synchronised (NTP not yet, or lost); UTC stamps carry quality bit 4 (16)\n",
        local_of(h["clock_unsynchronised_since_utc_ns"]));
  }
  if (const auto& rec = h["storage_recovery"]; rec.is_object()) {
    fmt::print(
        "storage recovered: corrupt database moved aside to {}; {} calibrations and {} "
        "activations restored from {}\n",
        rec.value("moved_aside", ""), rec.value("calibrations_restored", 0),
        rec.value("activations_restored", 0),
        rec["restored_from"].is_string() ? rec["restored_from"].get<std::string>()
                                         : std::string("no export"));
    if (h.contains("uncalibrated_after_recovery") && !h["uncalibrated_after_recovery"].empty()) {
      std::vector<std::string> ids;
      for (const auto& id : h["uncalibrated_after_recovery"]) ids.push_back(id.get<std::string>());
      fmt::print("uncalibrated after recovery: {} (plumbctl calib apply)\n", fmt::join(ids, ", "));
    }
  }
  if (const auto& u = r["uplink"]; u.is_object() && u.value("state", "disabled") != "disabled") {
    std::string line = fmt::format("uplink {} {}: {} sent, {} acknowledged, backlog {} samples",
                                   u.value("state", ""), u.value("broker", ""), u.value("sent", 0),
                                   u.value("acked", 0), u.value("backlog_samples", 0));
    if (u.value("cursor_utc_ns", 0) != 0) line += ", up to " + local_of(u["cursor_utc_ns"]);
    if (!u.value("last_error", "").empty()) line += "; last error: " + u.value("last_error", "");
    if (u.value("next_attempt_utc_ns", 0) != 0 && u.value("state", "") != "connected") {
      line += "; next attempt " + local_of(u["next_attempt_utc_ns"]);
    }
    fmt::print("{}\n", line);
  }
  print_alarm_counts(r);
  print_status_notes(r);
  return verdict.exit_code;
}

int run_sensors(const DaemonArgs& c) {
  json r;
  if (int e = call_daemon(c, Method::sensors, json::object(), &r); e != 0) return e;
  if (c.json) {
    print_json(r);
    return kExitOk;
  }
  fmt::print("{:<14} {:<6} {:<6} {:<11} {:>6} {:>9} {:>8}  {:<20}  {}\n", "SENSOR", "BUS", "LEVEL",
             "STATE", "CALIB", "READINGS", "FAILURES", time_heading("LAST READING"), "LAST ERROR");
  bool lost = false;
  for (const auto& s : r["sensors"]) {
    // "LOST": the database was started anew after corruption and this sensor's calibration
    // did not come back from the export; not an ordinary "no calibration" (0).
    const bool l = s.value("uncalibrated_after_recovery", false);
    lost |= l;
    fmt::print("{:<14} {:<6} {:<6} {:<11} {:>6} {:>9} {:>8}  {:<20}  {}\n", s.value("id", ""),
               s.value("bus", ""), s.value("level", ""), s.value("state", ""),
               l ? std::string("LOST") : std::to_string(s.value("calibration_id", 0)),
               s.value("readings", 0), s.value("failures", 0), local_of(s["latest_utc_ns"]),
               s.value("last_error", ""));
  }
  if (lost) {
    fmt::print(
        "LOST: uncalibrated after recovery: the database was corrupt and started anew, and "
        "this calibration could not be restored from the export (plumbctl calib apply)\n");
  }
  return kExitOk;
}

int run_reload(const DaemonArgs& c) {
  json r;
  // The reply comes once plumbd has reloaded (or refused); a storage move may take a while.
  if (int e = call_daemon(c, Method::reload, json::object(), &r, 120'000); e != 0) return e;
  return print_reload_outcome(r, c.json);
}

}  // namespace

void add_status_commands(CLI::App& app, const DaemonGroup& g) {
  auto* status = app.add_subcommand(
      "status", "plumbd's health: sensors, storage, threads\n  e.g. plumbctl status --json");
  add_daemon_options(status, *g.args);
  status->callback([a = g.args, code = g.exit_code] { *code = run_status(*a); });

  auto* sensors = app.add_subcommand(
      "sensors", "every configured sensor and its state\n  e.g. plumbctl sensors --local");
  add_daemon_options(sensors, *g.args);
  sensors->callback([a = g.args, code = g.exit_code] { *code = run_sensors(*a); });
  for (auto* cmd : {status, sensors}) cmd->footer(g.footer);
}

void add_reload_command(CLI::App& app, const DaemonGroup& g) {
  auto* reload = app.add_subcommand(
      "reload", "make plumbd re-read its configuration (admin)\n  e.g. plumbctl reload");
  add_daemon_options(reload, *g.args);
  reload->callback([a = g.args, code = g.exit_code] { *code = run_reload(*a); });
  reload->footer(g.footer);
}

}  // namespace plumbctl
