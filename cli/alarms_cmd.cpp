// SPDX-License-Identifier: Apache-2.0
// plumbctl alarms [--json] and plumbctl alarms ack ID --reason TEXT (docs/alarms.md,
// docs/protocol.md `alarms`, `alarms.ack`), and status's line counting them (the exit code
// they decide is status_exit.cpp's, with the other Nagios-style reasons).
#include <fmt/format.h>

#include <CLI/CLI.hpp>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "commands.hpp"
#include "daemon_call.hpp"
#include "daemon_client.hpp"

namespace plumbctl {
namespace {

using json = nlohmann::ordered_json;
using plumb::protocol::Method;

struct AlarmArgs {
  std::string socket;
  bool json = false;
  bool all = false;
  std::string id;
  std::string reason;
};

std::string value_text(const json& v) {
  return v.is_number() ? fmt::format("{:.6g}", v.get<double>()) : std::string("-");
}

int run_alarms(const AlarmArgs& a) {
  json r;
  if (int e = daemon_call(a.socket, Method::alarms, json::object(), &r); e != 0) return e;
  if (a.json) {
    fmt::print("{}\n", r.dump(2));
    return kExitOk;
  }
  const auto& c = r["counts"];
  fmt::print("{} alarms configured, {} active ({} alarm, {} warn, {} acknowledged)\n",
             c.value("configured", 0), c.value("active", 0), c.value("alarm", 0),
             c.value("warn", 0), c.value("acknowledged", 0));
  bool header = false;
  for (const auto& x : r["alarms"]) {
    if (!a.all && !x.value("active", false)) continue;
    if (!header) {
      fmt::print("{:<18} {:<13} {:<12} {:>12} {:>12} {:<6} {:<19}  {}\n", "ID", "KIND", "STATE",
                 "VALUE", "LIMIT", "UNIT", "SINCE", "NOTE");
      header = true;
    }
    std::string note;
    if (x.contains("acknowledged_by")) {
      note = fmt::format("acknowledged by {}: {}", x.value("acknowledged_by", ""),
                         x.value("reason", ""));
    } else if (x.value("suspect", false)) {
      note = "held: a sensor disagreement on its level";
    }
    fmt::print("{:<18} {:<13} {:<12} {:>12} {:>12} {:<6} {:<19}  {}\n", x.value("id", ""),
               x.value("kind", ""), x.value("state", ""), value_text(x["value"]),
               value_text(x["limit"]), x.value("unit", ""),
               x["since_utc_ns"].is_number_integer() && x["since_utc_ns"].get<std::int64_t>() != 0
                   ? format_local_time(x["since_utc_ns"].get<std::int64_t>())
                   : std::string("-"),
               note);
  }
  return kExitOk;
}

int run_ack(const AlarmArgs& a) {
  json r;
  const json params = {{"id", a.id}, {"reason", a.reason}};
  if (int e = daemon_call(a.socket, Method::alarms_ack, params, &r); e != 0) return e;
  if (a.json) {
    fmt::print("{}\n", r.dump(2));
    return kExitOk;
  }
  fmt::print("alarm {} acknowledged ({}, value {} {}, limit {})\n", r.value("id", ""),
             r.value("kind", ""), value_text(r["value"]), r.value("unit", ""),
             value_text(r["limit"]));
  return kExitOk;
}

}  // namespace

void print_alarm_counts(const nlohmann::ordered_json& status) {
  const auto it = status.find("alarms");
  if (it == status.end() || !it->is_object()) return;  // a daemon without alarms
  const auto& c = *it;
  if (c.value("configured", 0) == 0) return;
  fmt::print("alarms: {} configured, {} active ({} alarm, {} warn, {} acknowledged)\n",
             c.value("configured", 0), c.value("active", 0), c.value("alarm", 0),
             c.value("warn", 0), c.value("acknowledged", 0));
}

void register_alarms(CLI::App& app, int* exit_code) {
  auto a = std::make_shared<AlarmArgs>();
  auto* cmd = app.add_subcommand(
      "alarms",
      "the active alarms with their value and limit (--all: every configured one)\n"
      "  e.g. plumbctl alarms --all");
  cmd->add_flag("--all", a->all, "every configured alarm, active or not");
  cmd->add_option("--socket", a->socket,
                  "plumbd's socket (default $PLUMB_SOCKET or /run/plumb/plumbd.sock)");
  cmd->add_flag("--json", a->json, "JSON output for scripts (every configured alarm)");
  auto* ack = cmd->add_subcommand(
      "ack",
      "acknowledge an active alarm (admin)\n"
      "  e.g. plumbctl alarms ack plumb-L3 --reason \"crane on site, engineer informed\"");
  ack->add_option("ID", a->id, "the alarm's id")->required();
  ack->add_option("--reason", a->reason, "why it is acknowledged (stored with it)")->required();
  ack->add_option("--socket", a->socket,
                  "plumbd's socket (default $PLUMB_SOCKET or /run/plumb/plumbd.sock)");
  ack->add_flag("--json", a->json, "JSON output for scripts");
  ack->callback([a, exit_code] { *exit_code = run_ack(*a); });
  cmd->callback([a, cmd, exit_code] {
    if (cmd->got_subcommand("ack")) return;
    *exit_code = run_alarms(*a);
  });
  cmd->footer(
      "Exit codes: 0 ok, 2 usage or unknown alarm (or not active), 5 plumbd not running, 6 "
      "permission denied (ack needs the admin group).");
}

}  // namespace plumbctl
