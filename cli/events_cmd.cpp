// SPDX-License-Identifier: Apache-2.0
// plumbctl events: sensor state changes, calibrations, reloads, faults, as plumbd stored
// them (docs/protocol.md "events").
#include <fmt/format.h>

#include <CLI/CLI.hpp>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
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

struct EventArgs {
  std::string sensor;
  std::string from;
  std::string to;
  std::vector<std::string> kinds;
  std::int64_t limit = 100;
};

int run_events(const DaemonArgs& c, const EventArgs& a) {
  const std::int64_t now = plumb::utc_ns();
  json p = {{"limit", a.limit}};
  if (!a.sensor.empty()) p["sensor"] = a.sensor;
  if (!a.kinds.empty()) p["kinds"] = a.kinds;
  for (const auto& [arg, key] :
       {std::pair{&a.from, "from_utc_ns"}, std::pair{&a.to, "to_utc_ns"}}) {
    if (arg->empty()) continue;
    auto t = parse_time_arg(*arg, now);
    if (!t) {
      fmt::print(stderr, "plumbctl: {}\n", t.error().message);
      return kExitUsage;
    }
    p[key] = *t;
  }
  json r;
  if (int e = call_daemon(c, Method::events, p, &r); e != 0) return e;
  if (c.json) {
    print_json(r);
    return kExitOk;
  }
  if (c.csv) {
    fmt::print("utc,utc_ns,id,kind,sensor,detail,stored\n");
    for (const auto& e : r["events"]) {
      fmt::print("{}", csv_line({format_utc_iso(e.value("utc_ns", std::int64_t{0})),
                                 csv_of(e, "utc_ns"), csv_of(e, "id"), csv_of(e, "kind"),
                                 csv_of(e, "sensor"), csv_of(e, "detail"), csv_of(e, "stored")}));
    }
    return kExitOk;
  }
  fmt::print("{:<20} {:<18} {:<14} {}\n", time_heading("TIME"), "KIND", "SENSOR", "DETAIL");
  for (const auto& e : r["events"]) {
    // Not stored yet (writing is faulted): said on the line, as the daemon marks it.
    const std::string detail = e.value("stored", true)
                                   ? e.value("detail", "")
                                   : "[not stored yet] " + e.value("detail", "");
    fmt::print("{:<20} {:<18} {:<14} {}\n", local_of(e["utc_ns"]), e.value("kind", ""),
               e["sensor"].is_string() ? e["sensor"].get<std::string>() : "-", detail);
  }
  if (r.contains("storage_error")) {
    fmt::print(stderr, "plumbctl: stored events unavailable: {}\n", r.value("storage_error", ""));
  }
  return kExitOk;
}

}  // namespace

void add_events_command(CLI::App& app, const DaemonGroup& g) {
  auto ea = std::make_shared<EventArgs>();
  auto* events = app.add_subcommand("events",
                                    "sensor state changes, calibrations, reloads, faults\n  e.g. "
                                    "plumbctl events --from -1d --kind reload --csv");
  events->add_option("--sensor", ea->sensor, "only this sensor");
  events->add_option(
      "--kind", ea->kinds,
      "only these kinds (sensor_state, calibration_change, reload, access_denied, ...)");
  events->add_option("--from", ea->from, "start (forms as for history)");
  events->add_option("--to", ea->to, "end");
  events->add_option("--limit", ea->limit, "the most recent N (default 100)")
      ->check(CLI::Range(1, 10000));
  add_daemon_options(events, *g.args);
  events->add_flag("--csv", g.args->csv, "CSV: utc, utc_ns, id, kind, sensor, detail, stored")
      ->excludes(events->get_option("--json"));
  events->callback([a = g.args, ea, code = g.exit_code] { *code = run_events(*a, *ea); });
  events->footer(g.footer);
}

}  // namespace plumbctl
