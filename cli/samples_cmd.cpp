// SPDX-License-Identifier: Apache-2.0
// plumbctl latest, watch and history: a sensor's samples from plumbd, the latest, live, or
// over a time span (docs/protocol.md "latest", "watch", "history").
#include <fmt/format.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "commands.hpp"
#include "csv_out.hpp"
#include "daemon_call.hpp"
#include "daemon_client.hpp"
#include "daemon_commands.hpp"
#include "plumb/protocol/framing.hpp"
#include "plumb/time.hpp"
#include "time_args.hpp"

namespace plumbctl {
namespace {

using json = nlohmann::ordered_json;
using plumb::protocol::Method;

// note: appended after the row ("  [stale: ...]" for watch).
void print_sample_row(const json& s, const std::string& note = {}) {
  fmt::print("{:<14} {:<20} {:>9} {:>9} {:>9} {:>9} {:>8} {:>6}{}\n", s.value("sensor", ""),
             local_of(s["utc_ns"]), num(s["x_deg"]), num(s["y_deg"]), num(s["xt_deg"]),
             num(s["yt_deg"]), num(s["tilt_deg"]),
             s["calibration_id"].is_number() ? s["calibration_id"].dump() : "-", note);
}

// "  [stale: taken 3m12s before the watch began]"
std::string stale_note(std::int64_t age_ns) {
  const std::int64_t s = age_ns / plumb::kNsPerS;
  std::string age = s >= 3600 ? fmt::format("{}h{:02}m", s / 3600, (s % 3600) / 60)
                    : s >= 60 ? fmt::format("{}m{:02}s", s / 60, s % 60)
                              : fmt::format("{:.1f}s", static_cast<double>(age_ns) / 1e9);
  return fmt::format("  [stale: taken {} before the watch began]", age);
}

void print_sample_header() {
  fmt::print("{:<14} {:<20} {:>9} {:>9} {:>9} {:>9} {:>8} {:>6}\n", "SENSOR", time_heading("TIME"),
             "x_deg", "y_deg", "xt_deg", "yt_deg", "tilt_deg", "CALIB");
}

int run_latest(const DaemonArgs& c, const std::string& sensor) {
  json r;
  json p = json::object();
  if (!sensor.empty()) p["sensor"] = sensor;
  if (int e = call_daemon(c, Method::latest, p, &r); e != 0) return e;
  if (c.json) {
    print_json(r);
    return kExitOk;
  }
  if (c.csv) {
    fmt::print("{}", sample_csv_header());
    for (const auto& s : r["samples"]) fmt::print("{}", sample_csv_row(s));
    return kExitOk;
  }
  print_sample_header();
  for (const auto& s : r["samples"]) print_sample_row(s);
  return kExitOk;
}

struct WatchArgs {
  std::string sensor;
  std::int64_t count = 0;  // 0 = until interrupted
};

int run_watch(const DaemonArgs& c, const WatchArgs& a) {
  auto client = DaemonClient::connect(c.socket.empty() ? default_socket_path() : c.socket);
  if (!client) {
    fmt::print(stderr, "plumbctl: {}\n", client.error().message);
    return exit_for(client.error().code);
  }
  json p = json::object();
  if (!a.sensor.empty()) p["sensor"] = a.sensor;
  const std::string req = plumb::protocol::request_line(R"("watch")", Method::watch, p.dump());
  if (auto s = client->send_line(req); !s) {
    fmt::print(stderr, "plumbctl: {}\n", s.error().message);
    return exit_for(s.error().code);
  }
  auto first = client->read_line();
  if (!first) {
    fmt::print(stderr, "plumbctl: {}\n", first.error().message);
    return exit_for(first.error().code);
  }
  json reply = json::parse(*first, nullptr, false);
  if (reply.is_discarded() || !reply.contains("ok")) return kExitInternal;
  if (!reply["ok"].get<bool>()) {
    fmt::print(stderr, "plumbctl: watch: {}\n", reply["error"].value("message", "?"));
    return exit_for_daemon_error(reply["error"].value("code", 0));
  }
  if (!c.json) print_sample_header();
  // A reading taken before the watch began (the daemon starts with each sensor's latest,
  // however old) is stale: marked with its age, and not counted by --count.
  const std::int64_t started_utc_ns = plumb::utc_ns();
  std::int64_t seen = 0;
  while (a.count == 0 || seen < a.count) {
    auto line = client->read_line(-1);
    if (!line) {
      fmt::print(stderr, "plumbctl: {}\n", line.error().message);
      return exit_for(line.error().code);
    }
    json ev = json::parse(*line, nullptr, false);
    if (ev.is_discarded() || !ev.contains("reading")) continue;
    json& reading = ev["reading"];
    const std::int64_t t = reading.value("utc_ns", std::int64_t{0});
    const bool stale = t < started_utc_ns;
    if (c.json) {
      if (stale) {
        reading["stale"] = true;
        reading["age_s"] = static_cast<double>(started_utc_ns - t) / 1e9;
      }
      fmt::print("{}\n", reading.dump());
    } else {
      print_sample_row(reading, stale ? stale_note(started_utc_ns - t) : std::string());
    }
    std::fflush(stdout);
    if (!stale) ++seen;
  }
  return kExitOk;
}

// history's options: the span (shared with plot history, time_args.hpp) and --csv.
struct HistoryCommandArgs {
  HistoryArgs span;
  bool csv = false;
};

int run_history(const DaemonArgs& c, const HistoryCommandArgs& h) {
  const HistoryArgs& a = h.span;
  std::int64_t from = 0, to = 0;
  if (!parse_span(a.from, a.to, "", from, to)) return kExitUsage;
  json r;
  if (int e = call_daemon(c, Method::history, history_params(a, from, to), &r); e != 0) return e;
  if (c.json) {
    print_json(r);
    return kExitOk;
  }
  const std::string ax = a.raw ? "x" : "xt";
  const std::string ay = a.raw ? "y" : "yt";
  if (h.csv) {
    // calibration_id "2+3": the point mixes calibrations (docs/protocol.md "history").
    fmt::print(
        "utc,utc_ns,sensor,calibration_id,count,{0}_deg,{0}_min_deg,{0}_max_deg,{0}_std_deg,"
        "{1}_deg,{1}_min_deg,{1}_max_deg,{1}_std_deg\n",
        ax, ay);
    for (const auto& q : r["points"]) {
      fmt::print("{},{},{},{},{}", format_utc_iso(q["utc_ns"].get<std::int64_t>()),
                 q["utc_ns"].get<std::int64_t>(), csv_field(a.sensor), point_calibration(q),
                 q.value("count", 0));
      for (const auto& n : {ax, ay}) {
        for (const char* suffix : {"_deg", "_min_deg", "_max_deg", "_std_deg"}) {
          fmt::print(",{}", q[n + suffix].dump());
        }
      }
      fmt::print("\n");
    }
    return kExitOk;
  }
  fmt::print("sensor {}, {} values from {} ({} points, step {} s)\n", a.sensor,
             r.value("values", ""), r.value("source", ""), r["points"].size(),
             r.value("step_ns", std::int64_t{0}) / plumb::kNsPerS);
  fmt::print("{:<20} {:>6} {:>10} {:>10} {:>10} {:>10} {:>6}\n", time_heading("TIME"), "COUNT",
             ax + "_deg", ax + "_std", ay + "_deg", ay + "_std", "CALIB");
  bool mixed = false;
  for (const auto& q : r["points"]) {
    const std::string cal = point_calibration(q);
    mixed |= cal.find('+') != std::string::npos;
    fmt::print("{:<20} {:>6} {:>10} {:>10} {:>10} {:>10} {:>6}\n", local_of(q["utc_ns"]),
               q.value("count", 0), num(q[ax + "_deg"]), num(q[ax + "_std_deg"]),
               num(q[ay + "_deg"]), num(q[ay + "_std_deg"]), cal.empty() ? "-" : cal);
  }
  if (mixed) {
    fmt::print(
        "CALIB 2+3: the point mixes samples corrected with calibrations 2 and 3 (a "
        "calibration was applied within it); use fewer --points or a narrower span\n");
  }
  return kExitOk;
}

}  // namespace

void add_latest_command(CLI::App& app, const DaemonGroup& g) {
  auto latest_sensor = std::make_shared<std::string>();
  auto* latest = app.add_subcommand(
      "latest",
      "the latest sample of each sensor (raw and corrected)\n  e.g. plumbctl latest L1-wit --csv");
  latest->add_option("SENSOR", *latest_sensor, "only this sensor");
  add_daemon_options(latest, *g.args);
  latest->add_flag("--csv", g.args->csv, "CSV (columns as plumbctl export)")
      ->excludes(latest->get_option("--json"));
  latest->callback(
      [a = g.args, latest_sensor, code = g.exit_code] { *code = run_latest(*a, *latest_sensor); });

  latest->footer(g.footer);
}

void add_watch_history_commands(CLI::App& app, const DaemonGroup& g) {
  auto wa = std::make_shared<WatchArgs>();
  auto* watch = app.add_subcommand(
      "watch",
      "live corrected readings until interrupted; readings from before it began marked stale\n"
      "  e.g. plumbctl watch --sensor L1-wit --count 10");
  watch->add_option("--sensor", wa->sensor, "only this sensor");
  watch->add_option("--count", wa->count, "stop after N fresh readings (stale ones not counted)")
      ->check(CLI::NonNegativeNumber);
  add_daemon_options(watch, *g.args);
  watch->callback([a = g.args, wa, code = g.exit_code] { *code = run_watch(*a, *wa); });

  auto ha = std::make_shared<HistoryCommandArgs>();
  auto* history = app.add_subcommand(
      "history",
      "a sensor's tilt over a time span, as N points; the first starts at the span's first "
      "sample\n  e.g. plumbctl history L1-wit --from \"2026-12-17 21:40\" --to now --points 50 "
      "--csv");
  history->add_option("SENSOR", ha->span.sensor, "sensor id")->required();
  history->add_option("--from", ha->span.from, "start (default -1d); TIME: " + time_forms_help());
  history->add_option("--to", ha->span.to, "end (same forms; default now)");
  history->add_option("--points", ha->span.points, "about this many points (default 1000)")
      ->check(CLI::Range(1, 100000));
  history->add_flag("--raw", ha->span.raw,
                    "raw device axes x_deg/y_deg instead of corrected xt_deg/yt_deg");
  auto* csv = history->add_flag(
      "--csv", ha->csv,
      "CSV: utc (RFC 3339 UTC, ms), utc_ns, sensor, calibration_id (2+3: mixed), count, ...");
  add_daemon_options(history, *g.args);
  csv->excludes(history->get_option("--json"));
  history->callback([a = g.args, ha, code = g.exit_code] { *code = run_history(*a, *ha); });

  history->footer(g.footer);
  watch->footer(std::string("The first line of a sensor may be its latest reading from before "
                            "the watch began (a sensor that stopped answering keeps it): it is "
                            "marked [stale: taken AGE before the watch began] (JSON: \"stale\": "
                            "true, \"age_s\") and not counted by --count.\n") +
                g.footer);
}

}  // namespace plumbctl
