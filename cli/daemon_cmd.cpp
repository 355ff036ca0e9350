// plumbctl's daemon commands: status, sensors, latest, tower, watch, history, events, reload
// and calib show|history|apply|rollback, over plumbd's socket (docs/protocol.md).
//
// Tables for people (local time), --json for scripts (the daemon's "result", times as
// utc_ns and ISO 8601 UTC). Exit codes (commands.hpp): 0 ok, 2 usage or unknown sensor,
// 3 unreadable or rejected calibration file, 5 daemon not running or unavailable, 6
// permission denied, 70 protocol violation.
#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "commands.hpp"
#include "daemon_client.hpp"
#include "plumb/time.hpp"

namespace plumbctl {
namespace {

constexpr int kErrorBusy = 14;  // docs/protocol.md, error codes: the request was not taken

using json = nlohmann::ordered_json;

struct Common {
  std::string socket;
  bool json = false;
};

void add_common(CLI::App* cmd, Common& c, bool with_json = true) {
  cmd->add_option("--socket", c.socket, "plumbd's socket (default $PLUMB_SOCKET or /run/plumb/plumbd.sock)");
  if (with_json) cmd->add_flag("--json", c.json, "JSON output for scripts");
}

std::string socket_of(const Common& c) { return c.socket.empty() ? default_socket_path() : c.socket; }

int exit_for(ClientErrc e) {
  switch (e) {
    case ClientErrc::not_running: return kExitUnavailable;
    case ClientErrc::permission: return kExitPermission;
    case ClientErrc::timeout:
    case ClientErrc::closed:
    case ClientErrc::io: return kExitUnavailable;
  }
  return kExitInternal;
}

int exit_for_daemon_error(int code) {
  switch (code) {
    case 4:  // invalid_params
    case 7:  // not_found
      return kExitUsage;
    case 9:  // calibration_rejected
      return kExitInput;
    case 6:  // permission_denied
      return kExitPermission;
    case 8:   // storage_error
    case 10:  // too_many_clients
    case 13:  // unavailable
    case 14:  // busy
    case 15:  // storage_timeout
      return kExitUnavailable;
    default: return kExitInternal;
  }
}

// Sends one request; on success *result holds the reply's "result". Prints the failure and
// returns its exit code otherwise.
int call(const Common& c, const std::string& method, const json& params, json* result) {
  auto client = DaemonClient::connect(socket_of(c));
  if (!client) {
    fmt::print(stderr, "plumbctl: {}\n", client.error().message);
    return exit_for(client.error().code);
  }
  json req = {{"v", 1}, {"id", 1}, {"method", method}, {"params", params}};
  json reply;
  // Error 14 (busy: the daemon's storage queue is full) means the request was not taken, so
  // it is sent again on the same connection, backing off 0.1, 0.2, 0.4, 0.8, then 1 s, for
  // about 10 s in all, before it is reported (docs/protocol.md, error codes).
  std::chrono::milliseconds backoff{100};
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  for (;;) {
    if (auto s = client->send_line(req.dump()); !s) {
      fmt::print(stderr, "plumbctl: {}\n", s.error().message);
      return exit_for(s.error().code);
    }
    auto line = client->read_line();
    if (!line) {
      fmt::print(stderr, "plumbctl: {}\n", line.error().message);
      return exit_for(line.error().code);
    }
    reply = json::parse(*line, nullptr, false);
    if (reply.is_discarded() || !reply.is_object() || !reply.contains("ok")) {
      fmt::print(stderr, "plumbctl: plumbd sent something that is not a protocol reply\n");
      return kExitInternal;
    }
    const bool busy = !reply["ok"].get<bool>() && reply["error"].is_object() &&
                      reply["error"].value("code", 0) == kErrorBusy;
    if (!busy || std::chrono::steady_clock::now() + backoff > give_up) break;
    if (backoff.count() == 100) {
      fmt::print(stderr, "plumbctl: {}: plumbd is busy with other storage requests; retrying\n",
                 method);
    }
    std::this_thread::sleep_for(backoff);
    backoff = std::min(backoff * 2, std::chrono::milliseconds(1000));
  }
  if (!reply["ok"].get<bool>()) {
    const auto& e = reply["error"];
    fmt::print(stderr, "plumbctl: {}: {} (error {} {})\n", method, e.value("message", "?"),
               e.value("code", 0), e.value("name", "?"));
    return exit_for_daemon_error(e.value("code", 0));
  }
  *result = reply["result"];
  return kExitOk;
}

std::string num(const json& v, int decimals = 4) {
  if (v.is_number()) return fmt::format("{:.{}f}", v.get<double>(), decimals);
  return "-";
}

std::string local_of(const json& utc_ns) {
  return utc_ns.is_number_integer() ? format_local_time(utc_ns.get<std::int64_t>()) : std::string("-");
}

void print_json(const json& j) { fmt::print("{}\n", j.dump(2)); }

// ---- commands ------------------------------------------------------------------------

int run_status(const Common& c) {
  json r;
  if (int e = call(c, "status", json::object(), &r); e != 0) return e;
  if (c.json) {
    print_json(r);
    return kExitOk;
  }
  const auto& d = r["daemon"];
  const auto& h = r["health"];
  fmt::print("plumbd pid {}, protocol {}, up since {}, tower {}\n", d.value("pid", 0),
             d.value("protocol", 0), local_of(d["started_utc_ns"]), r.value("tower", ""));
  fmt::print("configuration {}\n", d.value("config", ""));
  fmt::print("{}\n", h.value("summary", ""));
  if (const auto& rec = h["storage_recovery"]; rec.is_object()) {
    fmt::print("storage recovered: corrupt database moved aside to {}; {} calibrations and {} "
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
  if (!h.value("scheduler_alive", true) || !h.value("writer_alive", true)) return kExitUnavailable;
  return kExitOk;
}

int run_sensors(const Common& c) {
  json r;
  if (int e = call(c, "sensors", json::object(), &r); e != 0) return e;
  if (c.json) {
    print_json(r);
    return kExitOk;
  }
  fmt::print("{:<14} {:<6} {:<6} {:<11} {:>6} {:>9} {:>8}  {:<19}  {}\n", "SENSOR", "BUS", "LEVEL",
             "STATE", "CALIB", "READINGS", "FAILURES", "LAST READING", "LAST ERROR");
  bool lost = false;
  for (const auto& s : r["sensors"]) {
    // "LOST": the database was started anew after corruption and this sensor's calibration
    // did not come back from the export; not an ordinary "no calibration" (0).
    const bool l = s.value("uncalibrated_after_recovery", false);
    lost |= l;
    fmt::print("{:<14} {:<6} {:<6} {:<11} {:>6} {:>9} {:>8}  {:<19}  {}\n", s.value("id", ""),
               s.value("bus", ""), s.value("level", ""), s.value("state", ""),
               l ? std::string("LOST") : std::to_string(s.value("calibration_id", 0)),
               s.value("readings", 0), s.value("failures", 0), local_of(s["latest_utc_ns"]),
               s.value("last_error", ""));
  }
  if (lost) {
    fmt::print("LOST: uncalibrated after recovery: the database was corrupt and started anew, and "
               "this calibration could not be restored from the export (plumbctl calib apply)\n");
  }
  return kExitOk;
}

void print_sample_row(const json& s) {
  fmt::print("{:<14} {:<19} {:>9} {:>9} {:>9} {:>9} {:>8} {:>6}\n", s.value("sensor", ""),
             local_of(s["utc_ns"]), num(s["x_deg"]), num(s["y_deg"]), num(s["xt_deg"]),
             num(s["yt_deg"]), num(s["tilt_deg"]), s["calibration_id"].is_number() ? s["calibration_id"].dump() : "-");
}

void print_sample_header() {
  fmt::print("{:<14} {:<19} {:>9} {:>9} {:>9} {:>9} {:>8} {:>6}\n", "SENSOR", "TIME", "x_deg",
             "y_deg", "xt_deg", "yt_deg", "tilt_deg", "CALIB");
}

int run_latest(const Common& c, const std::string& sensor) {
  json r;
  json p = json::object();
  if (!sensor.empty()) p["sensor"] = sensor;
  if (int e = call(c, "latest", p, &r); e != 0) return e;
  if (c.json) {
    print_json(r);
    return kExitOk;
  }
  print_sample_header();
  for (const auto& s : r["samples"]) print_sample_row(s);
  return kExitOk;
}

int run_tower(const Common& c) {
  json r;
  if (int e = call(c, "tower", json::object(), &r); e != 0) return e;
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
  fmt::print("top displacement: dn {:.1f} mm, de {:.1f} mm (tower frame dx {:.1f} mm, dy {:.1f} mm)\n",
             t.value("dn_m", 0.0) * 1000.0, t.value("de_m", 0.0) * 1000.0,
             t.value("dx_t_m", 0.0) * 1000.0, t.value("dy_t_m", 0.0) * 1000.0);
  return kExitOk;
}

struct WatchArgs {
  std::string sensor;
  std::int64_t count = 0;  // 0 = until interrupted
};

int run_watch(const Common& c, const WatchArgs& a) {
  auto client = DaemonClient::connect(socket_of(c));
  if (!client) {
    fmt::print(stderr, "plumbctl: {}\n", client.error().message);
    return exit_for(client.error().code);
  }
  json p = json::object();
  if (!a.sensor.empty()) p["sensor"] = a.sensor;
  json req = {{"v", 1}, {"id", "watch"}, {"method", "watch"}, {"params", p}};
  if (auto s = client->send_line(req.dump()); !s) {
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
  std::int64_t seen = 0;
  while (a.count == 0 || seen < a.count) {
    auto line = client->read_line(-1);
    if (!line) {
      fmt::print(stderr, "plumbctl: {}\n", line.error().message);
      return exit_for(line.error().code);
    }
    json ev = json::parse(*line, nullptr, false);
    if (ev.is_discarded() || !ev.contains("reading")) continue;
    if (c.json) {
      fmt::print("{}\n", ev["reading"].dump());
    } else {
      print_sample_row(ev["reading"]);
    }
    std::fflush(stdout);
    ++seen;
  }
  return kExitOk;
}

struct HistoryArgs {
  std::string sensor;
  std::string from = "-1d";
  std::string to = "now";
  std::int64_t points = 1000;
  bool raw = false;
  bool csv = false;
};

int run_history(const Common& c, const HistoryArgs& a) {
  const std::int64_t now = plumb::utc_ns();
  auto from = parse_time_arg(a.from, now);
  auto to = parse_time_arg(a.to, now);
  if (!from || !to) {
    fmt::print(stderr, "plumbctl: {}\n", (!from ? from.error() : to.error()).message);
    return kExitUsage;
  }
  json r;
  json p = {{"sensor", a.sensor}, {"from_utc_ns", *from}, {"to_utc_ns", *to},
            {"points", a.points}, {"values", a.raw ? "raw" : "corrected"}};
  if (int e = call(c, "history", p, &r); e != 0) return e;
  if (c.json) {
    print_json(r);
    return kExitOk;
  }
  const std::string ax = a.raw ? "x" : "xt";
  const std::string ay = a.raw ? "y" : "yt";
  if (a.csv) {
    fmt::print("utc,count,{0}_deg,{0}_min_deg,{0}_max_deg,{0}_std_deg,{1}_deg,{1}_min_deg,{1}_max_deg,{1}_std_deg\n",
               ax, ay);
    for (const auto& q : r["points"]) {
      fmt::print("{},{}", format_utc_iso(q["utc_ns"].get<std::int64_t>()), q.value("count", 0));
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
  fmt::print("{:<19} {:>6} {:>10} {:>10} {:>10} {:>10}\n", "TIME", "COUNT", ax + "_deg",
             ax + "_std", ay + "_deg", ay + "_std");
  for (const auto& q : r["points"]) {
    fmt::print("{:<19} {:>6} {:>10} {:>10} {:>10} {:>10}\n", local_of(q["utc_ns"]), q.value("count", 0),
               num(q[ax + "_deg"]), num(q[ax + "_std_deg"]), num(q[ay + "_deg"]),
               num(q[ay + "_std_deg"]));
  }
  return kExitOk;
}

struct EventArgs {
  std::string sensor;
  std::string from;
  std::string to;
  std::vector<std::string> kinds;
  std::int64_t limit = 100;
};

int run_events(const Common& c, const EventArgs& a) {
  const std::int64_t now = plumb::utc_ns();
  json p = {{"limit", a.limit}};
  if (!a.sensor.empty()) p["sensor"] = a.sensor;
  if (!a.kinds.empty()) p["kinds"] = a.kinds;
  for (const auto& [arg, key] : {std::pair{&a.from, "from_utc_ns"}, std::pair{&a.to, "to_utc_ns"}}) {
    if (arg->empty()) continue;
    auto t = parse_time_arg(*arg, now);
    if (!t) {
      fmt::print(stderr, "plumbctl: {}\n", t.error().message);
      return kExitUsage;
    }
    p[key] = *t;
  }
  json r;
  if (int e = call(c, "events", p, &r); e != 0) return e;
  if (c.json) {
    print_json(r);
    return kExitOk;
  }
  fmt::print("{:<19} {:<18} {:<14} {}\n", "TIME", "KIND", "SENSOR", "DETAIL");
  for (const auto& e : r["events"]) {
    // Not stored yet (writing is faulted): said on the line, as the daemon marks it.
    const std::string detail =
        e.value("stored", true) ? e.value("detail", "") : "[not stored yet] " + e.value("detail", "");
    fmt::print("{:<19} {:<18} {:<14} {}\n", local_of(e["utc_ns"]), e.value("kind", ""),
               e["sensor"].is_string() ? e["sensor"].get<std::string>() : "-", detail);
  }
  if (r.contains("storage_error")) {
    fmt::print(stderr, "plumbctl: stored events unavailable: {}\n",
               r.value("storage_error", ""));
  }
  return kExitOk;
}

int run_reload(const Common& c) {
  json r;
  if (int e = call(c, "reload", json::object(), &r); e != 0) return e;
  if (c.json) {
    print_json(r);
  } else {
    fmt::print("reload requested; 'plumbctl events --kind reload' shows when it happened\n");
  }
  return kExitOk;
}

std::string params_text(const json& ps) {
  std::string s;
  for (const auto& p : ps) {
    s += fmt::format("{}{} = {:.5f}", s.empty() ? "" : ", ", p.value("name", ""), p.value("value", 0.0));
  }
  return s;
}

int run_calib_show(const Common& c, const std::string& sensor) {
  json r;
  json p = json::object();
  if (!sensor.empty()) p["sensor"] = sensor;
  if (int e = call(c, "calib.show", p, &r); e != 0) return e;
  if (c.json) {
    print_json(r);
    return kExitOk;
  }
  fmt::print("{:<14} {:>6} {:<9} {:<19} {}\n", "SENSOR", "CALIB", "MODEL", "APPLIED", "PARAMETERS");
  for (const auto& s : r["sensors"]) {
    const auto& cal = s["calibration"];
    if (cal.is_null()) {
      fmt::print("{:<14} {:>6} {:<9} {:<19} {}\n", s.value("sensor", ""), 0, "-", "-",
                 "none (nominal mapping and yaw only)");
      continue;
    }
    fmt::print("{:<14} {:>6} {:<9} {:<19} {}\n", s.value("sensor", ""), s.value("calibration_id", 0),
               cal.value("model", ""), local_of(cal["applied_utc_ns"]), params_text(cal["parameters"]));
  }
  return kExitOk;
}

int run_calib_history(const Common& c, const std::string& sensor) {
  json r;
  json p = json::object();
  if (!sensor.empty()) p["sensor"] = sensor;
  if (int e = call(c, "calib.history", p, &r); e != 0) return e;
  if (c.json) {
    print_json(r);
    return kExitOk;
  }
  for (const auto& s : r["sensors"]) {
    fmt::print("sensor {}\n", s.value("sensor", ""));
    fmt::print("  {:>6} {:<9} {:<19} {:<28} {}\n", "CALIB", "MODEL", "APPLIED", "BY", "PARAMETERS");
    for (const auto& cal : s["calibrations"]) {
      fmt::print("  {:>6} {:<9} {:<19} {:<28} {}\n", cal.value("id", 0), cal.value("model", ""),
                 local_of(cal["applied_utc_ns"]), cal.value("applied_by", "").substr(0, 28),
                 params_text(cal["parameters"]));
    }
    fmt::print("  activations:\n");
    for (const auto& x : s["activations"]) {
      fmt::print("  {:<19} calibration {:>4}  by {}  ({})\n", local_of(x["utc_ns"]),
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
};

int run_calib_apply(const Common& c, const ApplyArgs& a) {
  std::ifstream in(a.file);
  if (!in) {
    fmt::print(stderr, "plumbctl: {}: cannot read\n", a.file);
    return kExitInput;
  }
  std::stringstream ss;
  ss << in.rdbuf();
  json doc = json::parse(ss.str(), nullptr, false);
  if (doc.is_discarded() || !doc.is_object()) {
    fmt::print(stderr, "plumbctl: {}: not a JSON object (a calib solve --json output or an "
               "exported calibration)\n", a.file);
    return kExitInput;
  }
  json p = {{"sensor", a.sensor}, {"document", doc},
            {"reason", a.reason.empty() ? fmt::format("plumbctl calib apply --file {}", a.file) : a.reason}};
  if (!a.model.empty()) p["model"] = a.model;
  json r;
  if (int e = call(c, "calib.apply", p, &r); e != 0) return e;
  if (c.json) {
    print_json(r);
    return kExitOk;
  }
  fmt::print("sensor {}: calibration {} ({}: {}) active from {}\n", a.sensor,
             r.value("calibration_id", 0), r["calibration"].value("model", ""),
             params_text(r["calibration"]["parameters"]), local_of(r["effective_utc_ns"]));
  return kExitOk;
}

int run_calib_rollback(const Common& c, const std::string& sensor) {
  json r;
  if (int e = call(c, "calib.rollback", {{"sensor", sensor}}, &r); e != 0) return e;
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

void register_daemon(CLI::App& app, int* exit_code) {
  const char* footer =
      "Talks to plumbd over its socket. Exit codes: 0 ok, 2 usage or unknown sensor, 3 "
      "unreadable or rejected calibration file, 5 plumbd not running or unavailable, 6 "
      "permission denied, 70 protocol error.";
  auto common = std::make_shared<Common>();

  auto* status = app.add_subcommand("status", "plumbd's health: sensors, storage, threads");
  add_common(status, *common);
  status->callback([common, exit_code] { *exit_code = run_status(*common); });

  auto* sensors = app.add_subcommand("sensors", "every configured sensor and its state");
  add_common(sensors, *common);
  sensors->callback([common, exit_code] { *exit_code = run_sensors(*common); });

  auto latest_sensor = std::make_shared<std::string>();
  auto* latest = app.add_subcommand("latest", "the latest sample of each sensor (raw and corrected)");
  latest->add_option("SENSOR", *latest_sensor, "only this sensor");
  add_common(latest, *common);
  latest->callback([common, latest_sensor, exit_code] { *exit_code = run_latest(*common, *latest_sensor); });

  auto* tower = app.add_subcommand("tower", "per-level tilt and top displacement now");
  add_common(tower, *common);
  tower->callback([common, exit_code] { *exit_code = run_tower(*common); });

  auto wa = std::make_shared<WatchArgs>();
  auto* watch = app.add_subcommand("watch", "live corrected readings until interrupted");
  watch->add_option("--sensor", wa->sensor, "only this sensor");
  watch->add_option("--count", wa->count, "stop after N readings")->check(CLI::NonNegativeNumber);
  add_common(watch, *common);
  watch->callback([common, wa, exit_code] { *exit_code = run_watch(*common, *wa); });

  auto ha = std::make_shared<HistoryArgs>();
  auto* history = app.add_subcommand("history", "a sensor's tilt over a time span, as N points");
  history->add_option("SENSOR", ha->sensor, "sensor id")->required();
  history->add_option("--from", ha->from, "start: -30d, -12h, 2026-12-01, 2026-12-01T08:00 (local), ...Z (UTC); default -1d");
  history->add_option("--to", ha->to, "end (same forms; default now)");
  history->add_option("--points", ha->points, "about this many points (default 1000)")->check(CLI::Range(1, 100000));
  history->add_flag("--raw", ha->raw, "raw device axes x_deg/y_deg instead of corrected xt_deg/yt_deg");
  auto* csv = history->add_flag("--csv", ha->csv, "CSV, times ISO 8601 UTC");
  add_common(history, *common);
  csv->excludes(history->get_option("--json"));
  history->callback([common, ha, exit_code] { *exit_code = run_history(*common, *ha); });

  auto ea = std::make_shared<EventArgs>();
  auto* events = app.add_subcommand("events", "sensor state changes, calibrations, reloads, faults");
  events->add_option("--sensor", ea->sensor, "only this sensor");
  events->add_option("--kind", ea->kinds, "only these kinds (sensor_state, calibration_change, reload, access_denied, ...)");
  events->add_option("--from", ea->from, "start (forms as for history)");
  events->add_option("--to", ea->to, "end");
  events->add_option("--limit", ea->limit, "the most recent N (default 100)")->check(CLI::Range(1, 10000));
  add_common(events, *common);
  events->callback([common, ea, exit_code] { *exit_code = run_events(*common, *ea); });

  auto* reload = app.add_subcommand("reload", "make plumbd re-read its configuration (admin)");
  add_common(reload, *common);
  reload->callback([common, exit_code] { *exit_code = run_reload(*common); });

  for (auto* cmd : {status, sensors, latest, tower, watch, history, events, reload}) cmd->footer(footer);

  // calib show|history|apply|rollback join `calib solve` (calib_cmd.cpp) in one group.
  CLI::App* cal = nullptr;
  try {
    cal = app.get_subcommand("calib");
  } catch (const CLI::OptionNotFound&) {
    cal = app.add_subcommand("calib", "inclinometer calibration");
    cal->require_subcommand(1);
  }
  auto cs = std::make_shared<std::string>();
  auto* show = cal->add_subcommand("show", "the active calibration of each sensor (plumbd)");
  show->add_option("SENSOR", *cs, "only this sensor");
  add_common(show, *common);
  show->callback([common, cs, exit_code] { *exit_code = run_calib_show(*common, *cs); });

  auto* hist = cal->add_subcommand("history", "every calibration and activation of a sensor (plumbd)");
  hist->add_option("SENSOR", *cs, "only this sensor");
  add_common(hist, *common);
  hist->callback([common, cs, exit_code] { *exit_code = run_calib_history(*common, *cs); });

  auto aa = std::make_shared<ApplyArgs>();
  auto* apply = cal->add_subcommand("apply", "store and activate a calibration document (plumbd, admin)");
  apply->add_option("SENSOR", aa->sensor, "sensor id")->required();
  apply->add_option("--file,-f", aa->file, "calib solve --json output, or an exported calibration")->required();
  apply->add_option("--model", aa->model, "additive or mounting (default: the document's recommendation)")
      ->check(CLI::IsMember({"additive", "mounting"}));
  apply->add_option("--reason", aa->reason, "recorded with the activation");
  add_common(apply, *common);
  apply->callback([common, aa, exit_code] { *exit_code = run_calib_apply(*common, *aa); });

  auto* rollback = cal->add_subcommand("rollback", "re-activate the previous calibration (plumbd, admin)");
  rollback->add_option("SENSOR", *cs, "sensor id")->required();
  add_common(rollback, *common);
  rollback->callback([common, cs, exit_code] { *exit_code = run_calib_rollback(*common, *cs); });
  for (auto* cmd : {show, hist, apply, rollback}) cmd->footer(footer);
}

}  // namespace plumbctl
