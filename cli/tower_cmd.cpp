// SPDX-License-Identifier: Apache-2.0
// plumbctl tower, tower set-reference and tower history: per-level tilt and top
// displacement, the tower's reference epoch, and the change since it over time
// (docs/protocol.md "tower", "Tower reference epochs").
#include <fmt/format.h>

#include <CLI/CLI.hpp>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "commands.hpp"
#include "daemon_call.hpp"
#include "daemon_client.hpp"
#include "daemon_commands.hpp"
#include "plumb/time.hpp"
#include "time_args.hpp"

namespace plumbctl {
namespace {

using json = nlohmann::ordered_json;
using plumb::protocol::Method;

struct TowerArgs {
  std::string since;  // "", "reference" or a time (forms as for history --from)
};

std::string mm(const json& metres) {
  return metres.is_number() ? fmt::format("{:.1f}", metres.get<double>() * 1000.0) : "-";
}

// "reference 3 set by uid 0 at ..., epoch ..., stored values of ..." (tower --since, history).
std::string since_text(const json& s) {
  std::string head = s["reference_id"].is_number()
                         ? fmt::format("reference {} (set by {} at {})", s["reference_id"].dump(),
                                       s.value("set_by", ""), local_of(s["set_utc_ns"]))
                         : std::string("the stored values nearest the time");
  return fmt::format("{}: epoch {}, stored values of {}", head, local_of(s["epoch_utc_ns"]),
                     local_of(s["values_utc_ns"]));
}

int run_tower(const DaemonArgs& c, const TowerArgs& a) {
  json r;
  json p = json::object();
  if (!a.since.empty() && !since_param(a.since, "", p)) return kExitUsage;
  if (int e = call_daemon(c, Method::tower, p, &r); e != 0) return e;
  if (c.json) {
    print_json(r);
    return kExitOk;
  }
  fmt::print("tower {} at {} (bracket offset {}, base {})\n", r.value("tower", ""),
             local_of(r["utc_ns"]), r.value("bracket_offset", ""), r.value("base", "fixed"));
  fmt::print("{:<6} {:>9} {:>10} {:>10} {:>10} {:>10} {:>8}\n", "LEVEL", "height_m", "xt_deg",
             "yt_deg", "dn_mm", "de_mm", "SENSORS");
  for (const auto& l : r["levels"]) {
    const json d = l.contains("displacement") ? l["displacement"] : json::object();
    fmt::print("{:<6} {:>9} {:>10} {:>10} {:>10} {:>10} {:>8}\n", l.value("level", ""),
               num(l["height_m"], 1), num(l["xt_deg"]), num(l["yt_deg"]),
               d.contains("dn_m") ? fmt::format("{:.1f}", d["dn_m"].get<double>() * 1000.0) : "-",
               d.contains("de_m") ? fmt::format("{:.1f}", d["de_m"].get<double>() * 1000.0) : "-",
               l.value("sensors", 0));
  }
  const auto& t = r["top"];
  fmt::print(
      "top displacement: dn {:.1f} mm, de {:.1f} mm (tower frame dx {:.1f} mm, dy {:.1f} mm)\n",
      t.value("dn_m", 0.0) * 1000.0, t.value("de_m", 0.0) * 1000.0, t.value("dx_t_m", 0.0) * 1000.0,
      t.value("dy_t_m", 0.0) * 1000.0);
  if (r.contains("change")) {
    const auto& ch = r["change"];
    fmt::print("change since {} (base {}):\n", since_text(r["since"]), ch.value("base", ""));
    fmt::print("{:<6} {:>9} {:>10} {:>10}\n", "LEVEL", "height_m", "dxt_deg", "dyt_deg");
    for (const auto& l : ch["levels"]) {
      fmt::print("{:<6} {:>9} {:>10} {:>10}\n", l.value("level", ""), num(l["height_m"], 1),
                 num(l["dxt_deg"]), num(l["dyt_deg"]));
    }
    const auto& d = ch["top"];
    fmt::print("top displacement change: dn {} mm, de {} mm (tower frame dx {} mm, dy {} mm)\n",
               mm(d["dn_m"]), mm(d["de_m"]), mm(d["dx_t_m"]), mm(d["dy_t_m"]));
  }
  return kExitOk;
}

int run_tower_set_reference(const DaemonArgs& c, const std::string& time) {
  json p = json::object();
  if (!time.empty()) {
    auto t = parse_time_arg(time, plumb::utc_ns());
    if (!t) {
      fmt::print(stderr, "plumbctl: {}\n", t.error().message);
      return kExitUsage;
    }
    p["utc_ns"] = *t;
  }
  json r;
  if (int e = call_daemon(c, Method::tower_set_reference, p, &r); e != 0) return e;
  if (c.json) {
    print_json(r);
    return kExitOk;
  }
  fmt::print("tower {}: {} (base {})\n", r.value("tower", ""), since_text(r), r.value("base", ""));
  fmt::print("{:<6} {:>10} {:>10}\n", "LEVEL", "xt_deg", "yt_deg");
  for (const auto& l : r["levels"]) {
    fmt::print("{:<6} {:>10} {:>10}\n",
               l["level"].is_string() ? l["level"].get<std::string>() : l["level"].dump(),
               num(l["xt_deg"]), num(l["yt_deg"]));
  }
  return kExitOk;
}

struct TowerHistoryArgs {
  std::string from = "-1d";
  std::string to = "now";
  std::string since = "reference";
  std::int64_t points = 1000;
  bool csv = false;
};

int run_tower_history(const DaemonArgs& c, const TowerHistoryArgs& a) {
  std::int64_t from = 0, to = 0;
  if (!parse_span(a.from, a.to, "", from, to)) return kExitUsage;
  json p = {{"from_utc_ns", from}, {"to_utc_ns", to}, {"points", a.points}};
  if (!since_param(a.since, "", p)) return kExitUsage;
  json r;
  if (int e = call_daemon(c, Method::tower_history, p, &r); e != 0) return e;
  if (c.json) {
    print_json(r);
    return kExitOk;
  }
  if (a.csv) {
    fmt::print(
        "utc,count,level,xt_deg,yt_deg,dxt_deg,dyt_deg,top_dx_t_m,top_dy_t_m,top_dn_m,top_de_m\n");
    for (const auto& q : r["points"]) {
      const auto& d = q["top_change"];
      for (const auto& l : q["levels"]) {
        fmt::print("{},{},{},{},{},{},{},{},{},{},{}\n",
                   format_utc_iso(q["utc_ns"].get<std::int64_t>()), q.value("count", 0),
                   l.value("level", ""), l["xt_deg"].dump(), l["yt_deg"].dump(),
                   l["dxt_deg"].dump(), l["dyt_deg"].dump(), d["dx_t_m"].dump(), d["dy_t_m"].dump(),
                   d["dn_m"].dump(), d["de_m"].dump());
      }
    }
    return kExitOk;
  }
  fmt::print("tower {}, change since {} (base {}; {} points, step {} s)\n", r.value("tower", ""),
             since_text(r["since"]), r.value("base", ""), r["points"].size(),
             r.value("step_ns", std::int64_t{0}) / plumb::kNsPerS);
  fmt::print("{:<20} {:>6} {:<6} {:>10} {:>10} {:>10} {:>10}\n", time_heading("TIME"), "COUNT",
             "LEVEL", "dxt_deg", "dyt_deg", "top_dn_mm", "top_de_mm");
  for (const auto& q : r["points"]) {
    const auto& d = q["top_change"];
    for (const auto& l : q["levels"]) {
      fmt::print("{:<20} {:>6} {:<6} {:>10} {:>10} {:>10} {:>10}\n", local_of(q["utc_ns"]),
                 q.value("count", 0), l.value("level", ""), num(l["dxt_deg"]), num(l["dyt_deg"]),
                 mm(d["dn_m"]), mm(d["de_m"]));
    }
  }
  if (r.value("skipped", 0) > 0) {
    fmt::print("{} points left out: their levels differ from the reference's\n",
               r.value("skipped", 0));
  }
  return kExitOk;
}

}  // namespace

void add_tower_commands(CLI::App& app, const DaemonGroup& g) {
  auto ta = std::make_shared<TowerArgs>();
  auto* tower = app.add_subcommand(
      "tower",
      "per-level tilt and top displacement now (and the change since a reference)\n"
      "  e.g. plumbctl tower --since reference");
  tower->add_option("--since", ta->since,
                    "also the change since TIME (forms as for history --from) or since the stored "
                    "reference: --since reference");
  add_daemon_options(tower, *g.args);
  auto set_time = std::make_shared<std::string>();
  auto* set_ref = tower->add_subcommand(
      "set-reference",
      "store the tower's reference epoch: now, or the stored values nearest TIME (admin)\n"
      "  e.g. plumbctl tower set-reference \"2026-12-01 12:00\"");
  set_ref->add_option("TIME", *set_time, "the epoch (forms as for history --from); default now");
  add_daemon_options(set_ref, *g.args);
  set_ref->callback([a = g.args, set_time, code = g.exit_code] {
    *code = run_tower_set_reference(*a, *set_time);
  });
  auto tha = std::make_shared<TowerHistoryArgs>();
  auto* tower_hist = tower->add_subcommand(
      "history",
      "the change since the reference over a time span, from the stored tower values\n"
      "  e.g. plumbctl tower history --from -7d --csv");
  tower_hist->add_option("--from", tha->from, "start (forms as for history; default -1d)");
  tower_hist->add_option("--to", tha->to, "end (default now)");
  tower_hist->add_option("--since", tha->since, "reference (default) or a TIME");
  tower_hist->add_option("--points", tha->points, "about this many points (default 1000)")
      ->check(CLI::Range(1, 100000));
  auto* tcsv = tower_hist->add_flag("--csv", tha->csv, "CSV, one line per point and level");
  add_daemon_options(tower_hist, *g.args);
  tcsv->excludes(tower_hist->get_option("--json"));
  tower_hist->callback(
      [a = g.args, tha, code = g.exit_code] { *code = run_tower_history(*a, *tha); });
  tower->callback([tower, a = g.args, ta, code = g.exit_code] {
    if (!tower->get_subcommands().empty()) return;  // set-reference or history ran
    *code = run_tower(*a, *ta);
  });

  for (auto* cmd : {tower, set_ref, tower_hist}) cmd->footer(g.footer);
}

}  // namespace plumbctl
