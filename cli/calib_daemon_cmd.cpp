// SPDX-License-Identifier: Apache-2.0
// plumbctl calib show, history, apply and rollback: the calibrations plumbd holds, and
// changing the active one (docs/protocol.md "calib.show" ... "calib.rollback").
#include <fmt/format.h>

#include <CLI/CLI.hpp>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "commands.hpp"
#include "csv_out.hpp"
#include "daemon_call.hpp"
#include "daemon_client.hpp"
#include "daemon_commands.hpp"
#include "plumb/time.hpp"
#include "time_args.hpp"

namespace plumbctl {
namespace {

using json = nlohmann::ordered_json;
using plumb::protocol::Method;

std::string params_text(const json& ps) {
  std::string s;
  for (const auto& p : ps) {
    s += fmt::format("{}{} = {:.5f}", s.empty() ? "" : ", ", p.value("name", ""),
                     p.value("value", 0.0));
  }
  return s;
}

int run_calib_show(const DaemonArgs& c, const std::string& sensor) {
  json r;
  json p = json::object();
  if (!sensor.empty()) p["sensor"] = sensor;
  if (int e = call_daemon(c, Method::calib_show, p, &r); e != 0) return e;
  if (c.json) {
    print_json(r);
    return kExitOk;
  }
  fmt::print("{:<14} {:>6} {:<9} {:<20} {}\n", "SENSOR", "CALIB", "MODEL", time_heading("APPLIED"),
             "PARAMETERS");
  for (const auto& s : r["sensors"]) {
    const auto& cal = s["calibration"];
    if (cal.is_null()) {
      fmt::print("{:<14} {:>6} {:<9} {:<20} {}\n", s.value("sensor", ""), 0, "-", time_heading("-"),
                 "none (nominal mapping and yaw only)");
      continue;
    }
    fmt::print("{:<14} {:>6} {:<9} {:<20} {}\n", s.value("sensor", ""),
               s.value("calibration_id", 0), cal.value("model", ""),
               local_of(cal["applied_utc_ns"]), params_text(cal["parameters"]));
  }
  return kExitOk;
}

int run_calib_history(const DaemonArgs& c, const std::string& sensor) {
  json r;
  json p = json::object();
  if (!sensor.empty()) p["sensor"] = sensor;
  if (int e = call_daemon(c, Method::calib_history, p, &r); e != 0) return e;
  if (c.json) {
    print_json(r);
    return kExitOk;
  }
  if (c.csv) {  // one line per calibration and per activation, oldest first within each
    fmt::print("record,sensor,calibration_id,utc,utc_ns,by,model,parameters,reason\n");
    for (const auto& s : r["sensors"]) {
      for (const auto& cal : s["calibrations"]) {
        fmt::print("{}",
                   csv_line({"calibration", csv_of(s, "sensor"), csv_of(cal, "id"),
                             format_utc_iso(cal.value("applied_utc_ns", std::int64_t{0})),
                             csv_of(cal, "applied_utc_ns"), csv_of(cal, "applied_by"),
                             csv_of(cal, "model"), csv_field(params_text(cal["parameters"])), ""}));
      }
      for (const auto& x : s["activations"]) {
        fmt::print(
            "{}", csv_line({"activation", csv_of(s, "sensor"), csv_of(x, "calibration_id"),
                            format_utc_iso(x.value("utc_ns", std::int64_t{0})), csv_of(x, "utc_ns"),
                            csv_of(x, "activated_by"), "", "", csv_of(x, "reason")}));
      }
    }
    return kExitOk;
  }
  for (const auto& s : r["sensors"]) {
    fmt::print("sensor {}\n", s.value("sensor", ""));
    fmt::print("  {:>6} {:<9} {:<20} {:<28} {}\n", "CALIB", "MODEL", time_heading("APPLIED"), "BY",
               "PARAMETERS");
    for (const auto& cal : s["calibrations"]) {
      fmt::print("  {:>6} {:<9} {:<20} {:<28} {}\n", cal.value("id", 0), cal.value("model", ""),
                 local_of(cal["applied_utc_ns"]), cal.value("applied_by", "").substr(0, 28),
                 params_text(cal["parameters"]));
    }
    fmt::print("  activations:\n");
    for (const auto& x : s["activations"]) {
      fmt::print("  {:<20} calibration {:>4}  by {}  ({})\n", local_of(x["utc_ns"]),
                 x.value("calibration_id", 0), x.value("activated_by", ""), x.value("reason", ""));
    }
  }
  return kExitOk;
}

struct ApplyArgs {
  std::string sensor;
  std::string file;
  std::string model;
  std::string reason;
  std::vector<std::int64_t> sessions;
  std::vector<std::string> overrides;
  std::string reprocess_from;
  bool no_wait = false;
};

// --reprocess-from TIME|all as calib.apply's reprocess_from_utc_ns (0 = every stored sample);
// false (after the message) when TIME does not parse.
bool reprocess_param(const ApplyArgs& a, json& p) {
  if (a.reprocess_from.empty()) return true;
  if (a.reprocess_from == "all") {
    p["reprocess_from_utc_ns"] = 0;
    return true;
  }
  auto t = parse_time_arg(a.reprocess_from, plumb::utc_ns());
  if (!t) {
    fmt::print(stderr, "plumbctl: --reprocess-from: {} (or 'all')\n", t.error().message);
    return false;
  }
  p["reprocess_from_utc_ns"] = *t;
  return true;
}

// Sends calib.apply, prints the calibration now active, and follows its reprocess job
// unless --no-wait.
int apply_and_follow(const DaemonArgs& c, const ApplyArgs& a, const json& p) {
  json r;
  if (int e = call_daemon(c, Method::calib_apply, p, &r); e != 0) return e;
  if (c.json) {
    fmt::print("{}\n", a.no_wait || !r["reprocess"].is_object() ? r.dump(2) : r.dump());
  } else {
    fmt::print("sensor {}: calibration {} ({}: {}) active from {}\n", a.sensor,
               r.value("calibration_id", 0), r["calibration"].value("model", ""),
               params_text(r["calibration"]["parameters"]), local_of(r["effective_utc_ns"]));
  }
  if (r["reprocess"].is_object() && !a.no_wait) {
    return follow_reprocess(c, r["reprocess"].value("job", std::int64_t{0}));
  }
  return kExitOk;
}

int run_calib_apply_sessions(const DaemonArgs& c, const ApplyArgs& a) {
  json p = {{"sensor", a.sensor}, {"sessions", a.sessions}};
  if (!a.model.empty()) p["model"] = a.model;
  if (!a.overrides.empty()) p["overrides"] = a.overrides;
  p["reason"] = a.reason.empty() ? "plumbctl calib apply --session" : a.reason;
  if (!reprocess_param(a, p)) return kExitUsage;
  return apply_and_follow(c, a, p);
}

int run_calib_apply(const DaemonArgs& c, const ApplyArgs& a) {
  if (!a.sessions.empty()) return run_calib_apply_sessions(c, a);
  if (a.file.empty()) {
    fmt::print(stderr, "plumbctl: calib apply: give --file FILE or --session ID\n");
    return kExitUsage;
  }
  std::ifstream in(a.file);
  if (!in) {
    fmt::print(stderr, "plumbctl: {}: cannot read\n", a.file);
    return kExitInput;
  }
  std::stringstream ss;
  ss << in.rdbuf();
  json doc = json::parse(ss.str(), nullptr, false);
  if (doc.is_discarded() || !doc.is_object()) {
    fmt::print(stderr,
               "plumbctl: {}: not a JSON object (a calib solve --json output or an "
               "exported calibration)\n",
               a.file);
    return kExitInput;
  }
  json p = {{"sensor", a.sensor},
            {"document", doc},
            {"reason",
             a.reason.empty() ? fmt::format("plumbctl calib apply --file {}", a.file) : a.reason}};
  if (!a.model.empty()) p["model"] = a.model;
  if (!reprocess_param(a, p)) return kExitUsage;
  return apply_and_follow(c, a, p);
}

int run_calib_rollback(const DaemonArgs& c, const std::string& sensor, const std::string& to) {
  json r;
  json p = {{"sensor", sensor}};
  if (!to.empty()) {
    if (to == "none") {
      p["to"] = "none";
    } else {
      char* end = nullptr;
      const long long id = std::strtoll(to.c_str(), &end, 10);
      if (end == to.c_str() || *end != '\0' || id < 1) {
        fmt::print(stderr, "plumbctl: --to '{}': a calibration id (calib history) or 'none'\n", to);
        return kExitUsage;
      }
      p["to"] = id;
    }
  }
  if (int e = call_daemon(c, Method::calib_rollback, p, &r); e != 0) return e;
  if (c.json) {
    print_json(r);
    return kExitOk;
  }
  const auto id = r.value("calibration_id", 0);
  if (id == 0) {
    fmt::print("sensor {}: rolled back to no calibration (nominal mapping only)\n", sensor);
  } else {
    fmt::print("sensor {}: rolled back to calibration {}\n", sensor, id);
  }
  return kExitOk;
}

}  // namespace

void add_calib_daemon_commands(CLI::App& calib, const DaemonGroup& g) {
  auto cs = std::make_shared<std::string>();
  auto* show = calib.add_subcommand(
      "show", "the active calibration of each sensor (plumbd)\n  e.g. plumbctl calib show L1-wit");
  show->add_option("SENSOR", *cs, "only this sensor");
  add_daemon_options(show, *g.args);
  show->callback([a = g.args, cs, code = g.exit_code] { *code = run_calib_show(*a, *cs); });

  auto* hist = calib.add_subcommand("history",
                                    "every calibration and activation of a sensor (plumbd)\n  e.g. "
                                    "plumbctl calib history L1-wit --csv");
  hist->add_option("SENSOR", *cs, "only this sensor");
  add_daemon_options(hist, *g.args);
  hist->add_flag("--csv", g.args->csv,
                 "CSV: record (calibration|activation), sensor, calibration_id, utc, utc_ns, by, "
                 "model, parameters, reason")
      ->excludes(hist->get_option("--json"));
  hist->callback([a = g.args, cs, code = g.exit_code] { *code = run_calib_history(*a, *cs); });

  auto aa = std::make_shared<ApplyArgs>();
  auto* apply = calib.add_subcommand("apply",
                                     "store and activate a calibration document (plumbd, admin)\n  "
                                     "e.g. plumbctl calib apply L1-wit --file solve.json");
  apply->add_option("SENSOR", aa->sensor, "sensor id")->required();
  auto* apply_file = apply->add_option("--file,-f", aa->file,
                                       "calib solve --json output, or an exported calibration");
  auto* apply_session = apply->add_option(
      "--session", aa->sessions, "solve from these sessions on plumbd (repeatable; provenance)");
  apply_file->excludes(apply_session);
  apply->add_option("--override", aa->overrides,
                    "accept a failed quality gate by name (recorded with the calibration)");
  apply->add_option("--reprocess-from", aa->reprocess_from,
                    "then re-correct stored samples from TIME (forms as for history) or 'all'");
  apply->add_flag("--no-wait", aa->no_wait, "do not follow the reprocess job's progress");
  apply
      ->add_option("--model", aa->model,
                   "additive or mounting (default: the document's recommendation)")
      ->check(CLI::IsMember({"additive", "mounting"}));
  apply->add_option("--reason", aa->reason, "recorded with the activation");
  add_daemon_options(apply, *g.args);
  apply->callback([a = g.args, aa, code = g.exit_code] { *code = run_calib_apply(*a, *aa); });

  auto rollback_to = std::make_shared<std::string>();
  auto* rollback = calib.add_subcommand(
      "rollback",
      "step back one calibration in the sensor's history, or --to one (plumbd, admin)\n"
      "  e.g. plumbctl calib rollback L1-wit --to 3");
  rollback->add_option("SENSOR", *cs, "sensor id")->required();
  rollback->add_option(
      "--to", *rollback_to,
      "activate this calibration id (calib history), or 'none' for no calibration");
  add_daemon_options(rollback, *g.args);
  rollback->callback([a = g.args, cs, rollback_to, code = g.exit_code] {
    *code = run_calib_rollback(*a, *cs, *rollback_to);
  });
  for (auto* cmd : {show, hist, apply, rollback}) cmd->footer(g.footer);
}

}  // namespace plumbctl
