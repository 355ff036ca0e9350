// SPDX-License-Identifier: Apache-2.0
// plumbctl's daemon commands: status, sensors, latest, tower (set-reference, history), watch,
// history, events, reload
// and calib show|history|apply|rollback, over plumbd's socket (docs/protocol.md).
//
// Tables for people (UTC with a Z, or --local: local time with its offset; time_args.hpp),
// --json for scripts (the daemon's "result", times as utc_ns and RFC 3339 UTC), --csv for
// history, latest, events and calib history (csv_out.hpp). Exit codes (commands.hpp): 0 ok, 2 usage or unknown sensor,
// 3 unreadable or rejected calibration file, 5 daemon not running or unavailable, 6
// permission denied, 70 protocol violation.
#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "commands.hpp"
#include "daemon_client.hpp"
#include "csv_out.hpp"
#include "daemon_notes.hpp"
#include "status_exit.hpp"
#include "time_args.hpp"
#include "plumb/digest.hpp"
#include "plumb/time.hpp"

namespace plumbctl {
namespace {

constexpr int kErrorBusy = 14;  // docs/protocol.md, error codes: the request was not taken

using json = nlohmann::ordered_json;

struct Common {
  std::string socket;
  bool json = false;
  bool csv = false;  // latest, events, calib history (csv_out.hpp)
};

void add_common(CLI::App* cmd, Common& c, bool with_json = true) {
  cmd->add_option("--socket", c.socket, "plumbd's socket (default $PLUMB_SOCKET or /run/plumb/plumbd.sock)");
  if (with_json) cmd->add_flag("--json", c.json, "JSON output for scripts");
  add_local_flag(cmd);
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
    case 9:   // calibration_rejected
    case 16:  // session_rejected
    case 17:  // upload_mismatch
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
int call(const Common& c, const std::string& method, const json& params, json* result,
         int timeout_ms = 30'000) {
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
    auto line = client->read_line(timeout_ms);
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
    fmt::print("clock UNSYNCHRONISED since {}: the kernel reports the wall clock not "
               "synchronised (NTP not yet, or lost); UTC stamps carry quality bit 4 (16)\n",
               local_of(h["clock_unsynchronised_since_utc_ns"]));
  }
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

int run_sensors(const Common& c) {
  json r;
  if (int e = call(c, "sensors", json::object(), &r); e != 0) return e;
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
    fmt::print("LOST: uncalibrated after recovery: the database was corrupt and started anew, and "
               "this calibration could not be restored from the export (plumbctl calib apply)\n");
  }
  return kExitOk;
}

// note: appended after the row ("  [stale: ...]" for watch).
void print_sample_row(const json& s, const std::string& note = {}) {
  fmt::print("{:<14} {:<20} {:>9} {:>9} {:>9} {:>9} {:>8} {:>6}{}\n", s.value("sensor", ""),
             local_of(s["utc_ns"]), num(s["x_deg"]), num(s["y_deg"]), num(s["xt_deg"]),
             num(s["yt_deg"]), num(s["tilt_deg"]), s["calibration_id"].is_number() ? s["calibration_id"].dump() : "-",
             note);
}

// "  [stale: taken 3m12s before the watch began]"
std::string stale_note(std::int64_t age_ns) {
  const std::int64_t s = age_ns / plumb::kNsPerS;
  std::string age = s >= 3600   ? fmt::format("{}h{:02}m", s / 3600, (s % 3600) / 60)
                    : s >= 60   ? fmt::format("{}m{:02}s", s / 60, s % 60)
                                : fmt::format("{:.1f}s", static_cast<double>(age_ns) / 1e9);
  return fmt::format("  [stale: taken {} before the watch began]", age);
}

void print_sample_header() {
  fmt::print("{:<14} {:<20} {:>9} {:>9} {:>9} {:>9} {:>8} {:>6}\n", "SENSOR", time_heading("TIME"), "x_deg",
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
  if (c.csv) {
    fmt::print("{}", sample_csv_header());
    for (const auto& s : r["samples"]) fmt::print("{}", sample_csv_row(s));
    return kExitOk;
  }
  print_sample_header();
  for (const auto& s : r["samples"]) print_sample_row(s);
  return kExitOk;
}

struct TowerArgs {
  std::string since;  // "", "reference" or a time (forms as for history --from)
};

// "since" for the daemon: "reference" or utc_ns; false (message printed) when not a time.
bool since_param(const std::string& text, json& p) {
  if (text == "reference") {
    p["since"] = "reference";
    return true;
  }
  auto t = parse_time_arg(text, plumb::utc_ns());
  if (!t) {
    fmt::print(stderr, "plumbctl: --since: {} (or \"reference\")\n", t.error().message);
    return false;
  }
  p["since"] = *t;
  return true;
}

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

int run_tower(const Common& c, const TowerArgs& a) {
  json r;
  json p = json::object();
  if (!a.since.empty() && !since_param(a.since, p)) return kExitUsage;
  if (int e = call(c, "tower", p, &r); e != 0) return e;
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

int run_tower_set_reference(const Common& c, const std::string& time) {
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
  if (int e = call(c, "tower.set_reference", p, &r); e != 0) return e;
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

int run_tower_history(const Common& c, const TowerHistoryArgs& a) {
  const std::int64_t now = plumb::utc_ns();
  auto from = parse_time_arg(a.from, now);
  auto to = parse_time_arg(a.to, now);
  if (!from || !to) {
    fmt::print(stderr, "plumbctl: {}\n", (!from ? from.error() : to.error()).message);
    return kExitUsage;
  }
  json p = {{"from_utc_ns", *from}, {"to_utc_ns", *to}, {"points", a.points}};
  if (!since_param(a.since, p)) return kExitUsage;
  json r;
  if (int e = call(c, "tower.history", p, &r); e != 0) return e;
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
  fmt::print("{:<20} {:>6} {:<6} {:>10} {:>10} {:>10} {:>10}\n", time_heading("TIME"), "COUNT", "LEVEL",
             "dxt_deg", "dyt_deg", "top_dn_mm", "top_de_mm");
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
    // calibration_id "2+3": the point mixes calibrations (docs/protocol.md "history").
    fmt::print("utc,utc_ns,sensor,calibration_id,count,{0}_deg,{0}_min_deg,{0}_max_deg,{0}_std_deg,"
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
    fmt::print("CALIB 2+3: the point mixes samples corrected with calibrations 2 and 3 (a "
               "calibration was applied within it); use fewer --points or a narrower span\n");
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
  if (c.csv) {
    fmt::print("utc,utc_ns,id,kind,sensor,detail,stored\n");
    for (const auto& e : r["events"]) {
      fmt::print("{}", csv_line({format_utc_iso(e.value("utc_ns", std::int64_t{0})),
                                 csv_of(e, "utc_ns"), csv_of(e, "id"), csv_of(e, "kind"),
                                 csv_of(e, "sensor"), csv_of(e, "detail"),
                                 csv_of(e, "stored")}));
    }
    return kExitOk;
  }
  fmt::print("{:<20} {:<18} {:<14} {}\n", time_heading("TIME"), "KIND", "SENSOR", "DETAIL");
  for (const auto& e : r["events"]) {
    // Not stored yet (writing is faulted): said on the line, as the daemon marks it.
    const std::string detail =
        e.value("stored", true) ? e.value("detail", "") : "[not stored yet] " + e.value("detail", "");
    fmt::print("{:<20} {:<18} {:<14} {}\n", local_of(e["utc_ns"]), e.value("kind", ""),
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
  // The reply comes once plumbd has reloaded (or refused); a storage move may take a while.
  if (int e = call(c, "reload", json::object(), &r, 120'000); e != 0) return e;
  return print_reload_outcome(r, c.json);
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
  fmt::print("{:<14} {:>6} {:<9} {:<20} {}\n", "SENSOR", "CALIB", "MODEL", time_heading("APPLIED"), "PARAMETERS");
  for (const auto& s : r["sensors"]) {
    const auto& cal = s["calibration"];
    if (cal.is_null()) {
      fmt::print("{:<14} {:>6} {:<9} {:<20} {}\n", s.value("sensor", ""), 0, "-", time_heading("-"),
                 "none (nominal mapping and yaw only)");
      continue;
    }
    fmt::print("{:<14} {:>6} {:<9} {:<20} {}\n", s.value("sensor", ""), s.value("calibration_id", 0),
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
  if (c.csv) {  // one line per calibration and per activation, oldest first within each
    fmt::print("record,sensor,calibration_id,utc,utc_ns,by,model,parameters,reason\n");
    for (const auto& s : r["sensors"]) {
      for (const auto& cal : s["calibrations"]) {
        fmt::print("{}", csv_line({"calibration", csv_of(s, "sensor"), csv_of(cal, "id"),
                                   format_utc_iso(cal.value("applied_utc_ns", std::int64_t{0})),
                                   csv_of(cal, "applied_utc_ns"), csv_of(cal, "applied_by"),
                                   csv_of(cal, "model"), csv_field(params_text(cal["parameters"])),
                                   ""}));
      }
      for (const auto& x : s["activations"]) {
        fmt::print("{}", csv_line({"activation", csv_of(s, "sensor"), csv_of(x, "calibration_id"),
                                   format_utc_iso(x.value("utc_ns", std::int64_t{0})),
                                   csv_of(x, "utc_ns"), csv_of(x, "activated_by"), "", "",
                                   csv_of(x, "reason")}));
      }
    }
    return kExitOk;
  }
  for (const auto& s : r["sensors"]) {
    fmt::print("sensor {}\n", s.value("sensor", ""));
    fmt::print("  {:>6} {:<9} {:<20} {:<28} {}\n", "CALIB", "MODEL", time_heading("APPLIED"), "BY", "PARAMETERS");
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

int follow_reprocess(const Common& c, std::int64_t job_id);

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
int run_calib_apply_sessions(const Common& c, const ApplyArgs& a);

int run_calib_apply(const Common& c, const ApplyArgs& a) {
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
    fmt::print(stderr, "plumbctl: {}: not a JSON object (a calib solve --json output or an "
               "exported calibration)\n", a.file);
    return kExitInput;
  }
  json p = {{"sensor", a.sensor}, {"document", doc},
            {"reason", a.reason.empty() ? fmt::format("plumbctl calib apply --file {}", a.file) : a.reason}};
  if (!a.model.empty()) p["model"] = a.model;
  if (!reprocess_param(a, p)) return kExitUsage;
  json r;
  if (int e = call(c, "calib.apply", p, &r); e != 0) return e;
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

int run_calib_rollback(const Common& c, const std::string& sensor, const std::string& to) {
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
  if (int e = call(c, "calib.rollback", p, &r); e != 0) return e;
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

// ---- field calibration sessions (docs/protocol.md "Calibration sessions") ------------

std::string session_line(const json& s) {
  return fmt::format("session {} of sensor {} ({}), started {}{}{}", s.value("session", 0),
                     s.value("sensor", ""), s.value("state", ""), local_of(s["start_utc_ns"]),
                     s["end_utc_ns"].is_number() ? ", stopped " + local_of(s["end_utc_ns"]) : "",
                     s.value("label", "").empty() ? "" : ", label \"" + s.value("label", "") + "\"");
}

struct SessionStartArgs {
  std::string sensor;
  std::string label;
};

int run_session_start(const Common& c, const SessionStartArgs& a) {
  json p = {{"sensor", a.sensor}};
  if (!a.label.empty()) p["label"] = a.label;
  json r;
  if (int e = call(c, "calib.session.start", p, &r); e != 0) return e;
  if (c.json) {
    print_json(r);
    return kExitOk;
  }
  fmt::print("{}\n", session_line(r));
  fmt::print("next: tilt the platform, let it settle, observe the prisms, then "
             "'plumbctl calib session mark {}'\n", r.value("session", 0));
  return kExitOk;
}

struct SessionIdArgs {
  std::int64_t session = 0;
  std::string note;
};

int run_session_mark(const Common& c, const SessionIdArgs& a) {
  json p = {{"session", a.session}};
  if (!a.note.empty()) p["note"] = a.note;
  json r;
  if (int e = call(c, "calib.session.mark", p, &r); e != 0) return e;
  if (c.json) {
    print_json(r);
    return kExitOk;
  }
  fmt::print("session {}: position {} marked at {}\n", a.session, r.value("mark", 0),
             local_of(r["utc_ns"]));
  return kExitOk;
}

int run_session_stop(const Common& c, const SessionIdArgs& a) {
  json r;
  if (int e = call(c, "calib.session.stop", {{"session", a.session}}, &r); e != 0) return e;
  if (c.json) {
    print_json(r);
    return kExitOk;
  }
  fmt::print("{}\n", session_line(r));
  fmt::print("{} marks, {} readings kept\n", r.value("marks", 0), r.value("readings", 0));
  return kExitOk;
}

struct SessionAddArgs {
  std::int64_t session = 0;
  std::string file;
  std::string format;
  std::string layout;
  std::optional<double> omega_deg;
  std::optional<double> window_s;
  std::optional<double> group_gap_s;
};

plumb::Result<std::string> read_file_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return plumb::fail(plumb::Errc::io_error, path + ": cannot read");
  std::stringstream ss;
  ss << in.rdbuf();
  if (in.bad()) return plumb::fail(plumb::Errc::io_error, path + ": read error");
  return ss.str();
}

void print_position_table(const json& table) {
  if (!table.is_object()) {
    fmt::print("no job file added yet ('plumbctl calib session add ID FILE')\n");
    return;
  }
  fmt::print("grouping: {} ({})\n", table.value("grouping", ""), table.value("grouping_note", ""));
  fmt::print("{:>3} {:>10} {:>10} {:>10} {:>10} {:>9} {:>9} {:>8} {:>8} {:>5}  {}\n", "POS",
             "geo_pitch", "geo_roll", "meas_pitch", "meas_roll", "d_pitch", "d_roll", "sigma_p",
             "sigma_r", "n", "FLAGS");
  for (const auto& p : table.value("positions", json::array())) {
    std::string flags;
    for (const auto& f : p.value("flags", json::array())) {
      const std::string name = f.is_object() ? f.value("flag", "") : f.get<std::string>();
      flags += (flags.empty() ? "" : ",") + name;
    }
    fmt::print("{:>3} {:>10} {:>10} {:>10} {:>10} {:>9} {:>9} {:>8} {:>8} {:>5}  {}\n",
               p.value("position", 0), num(p["geodetic_pitch_deg"]), num(p["geodetic_roll_deg"]),
               num(p["measured_pitch_deg"]), num(p["measured_roll_deg"]), num(p["diff_pitch_deg"]),
               num(p["diff_roll_deg"]), num(p["geodetic_pitch_sigma_deg"]),
               num(p["geodetic_roll_sigma_deg"]), p.value("n", 0), flags.empty() ? "-" : flags);
  }
  if (table.contains("spread") && table["spread"].is_object()) {
    fmt::print("tilt spread: {}\n", table["spread"].value("message", ""));
  }
}

void print_gates(const json& gates) {
  if (!gates.is_array() || gates.empty()) {
    fmt::print("quality gates: all pass\n");
    return;
  }
  fmt::print("quality gates that fail (calib apply refuses them unless --override FLAG):\n");
  for (const auto& g : gates) fmt::print("  {}\n", g.value("message", ""));
}

int run_session_add(const Common& c, const SessionAddArgs& a) {
  auto bytes = read_file_bytes(a.file);
  if (!bytes) {
    fmt::print(stderr, "plumbctl: {}\n", bytes.error().message);
    return kExitInput;
  }
  json layout = json::array();
  if (!a.layout.empty()) {
    auto l = load_layout_file(a.layout);
    if (!l) {
      fmt::print(stderr, "plumbctl: {}\n", l.error().message);
      return kExitInput;
    }
    for (const auto& lp : *l)
      layout.push_back({{"prism", lp.prism}, {"n_m", lp.p_m[0]}, {"e_m", lp.p_m[1]}, {"u_m", lp.p_m[2]}});
  }
  // In chunks of 32 KiB (docs/protocol.md calib.session.upload): a request line is bounded
  // by 64 KiB, real job files are not.
  constexpr std::size_t kChunk = 32 * 1024;
  std::string upload;
  std::size_t offset = 0;
  do {
    const std::string_view chunk = std::string_view(*bytes).substr(offset, kChunk);
    json p = {{"session", a.session}, {"offset", offset}, {"data", plumb::base64_encode(chunk)}};
    if (!upload.empty()) p["upload"] = upload;
    json r;
    if (int e = call(c, "calib.session.upload", p, &r); e != 0) return e;
    upload = r.value("upload", "");
    offset += chunk.size();
  } while (offset < bytes->size());
  json p = {{"session", a.session},
            {"upload", upload},
            {"name", std::filesystem::path(a.file).filename().string()},
            {"length", bytes->size()},
            {"sha256", plumb::sha256_hex(*bytes)}};
  if (!a.format.empty()) p["format"] = a.format;
  if (!layout.empty()) p["layout"] = layout;
  if (a.omega_deg) p["omega_deg"] = *a.omega_deg;
  if (a.window_s) p["window_s"] = *a.window_s;
  if (a.group_gap_s) p["group_gap_s"] = *a.group_gap_s;
  json r;
  if (int e = call(c, "calib.session.add", p, &r); e != 0) return e;
  if (c.json) {
    print_json(r);
    return kExitOk;
  }
  fmt::print("session {}: {} ({} bytes, sha256 {}) stored as file {}\n", a.session,
             r["file"].value("name", ""), r["file"].value("length", 0),
             r["file"].value("sha256", "").substr(0, 12), r["file"].value("file", 0));
  print_position_table(r["table"]);
  print_gates(r["gates"]);
  return kExitOk;
}

struct SessionShowArgs {
  std::int64_t session = 0;
  bool csv = false;
};

int run_session_show(const Common& c, const SessionShowArgs& a) {
  json r;
  if (int e = call(c, "calib.session.show", {{"session", a.session}}, &r); e != 0) return e;
  if (c.json) {
    print_json(r);
    return kExitOk;
  }
  if (a.csv) {
    if (!r["solve_csv"].is_string()) {
      fmt::print(stderr, "plumbctl: session {} has no job file yet\n", a.session);
      return kExitCompute;
    }
    fmt::print("{}", r["solve_csv"].get<std::string>());
    return kExitOk;
  }
  fmt::print("{}\n", session_line(r));
  fmt::print("{} marks, {} readings", r["marks"].size(), r.value("readings", 0));
  for (const auto& f : r["files"]) {
    fmt::print("; file {} {} ({} bytes, added {})", f.value("file", 0), f.value("name", ""),
               f.value("length", 0), local_of(f["added_utc_ns"]));
  }
  fmt::print("\n");
  print_position_table(r["table"]);
  if (r.contains("gates")) print_gates(r["gates"]);
  return kExitOk;
}

int run_session_list(const Common& c, const std::string& sensor) {
  json p = json::object();
  if (!sensor.empty()) p["sensor"] = sensor;
  json r;
  if (int e = call(c, "calib.session.list", p, &r); e != 0) return e;
  if (c.json) {
    print_json(r);
    return kExitOk;
  }
  fmt::print("{:>7} {:<14} {:<8} {:<20} {:<20} {:>5} {:>5}  {}\n", "SESSION", "SENSOR", "STATE",
             time_heading("STARTED"), time_heading("STOPPED"), "MARKS", "FILES", "LABEL");
  for (const auto& s : r["sessions"]) {
    fmt::print("{:>7} {:<14} {:<8} {:<20} {:<20} {:>5} {:>5}  {}\n", s.value("session", 0),
               s.value("sensor", ""), s.value("state", ""), local_of(s["start_utc_ns"]),
               local_of(s["end_utc_ns"]), s.value("marks", 0), s.value("files", 0),
               s.value("label", ""));
  }
  return kExitOk;
}

void print_job_progress(const json& j, bool terminal) {
  const double f = j.value("fraction", 0.0);
  if (!terminal) {
    fmt::print("{}\n", j.dump());
    std::fflush(stdout);
    return;
  }
  const int width = 40;
  const int filled = static_cast<int>(f * width + 0.5);
  fmt::print("\rreprocess job {} [{}{}] {:5.1f}% {}/{} {}", j.value("job", 0),
             std::string(static_cast<std::size_t>(filled), '#'),
             std::string(static_cast<std::size_t>(width - filled), '.'), f * 100.0,
             j.value("done", 0), j.value("total", 0), j.value("state", ""));
  std::fflush(stdout);
}

// Polls calib.reprocess.status until the job is done or failed: a bar on a terminal, one
// JSON object per line otherwise.
int follow_reprocess(const Common& c, std::int64_t job_id) {
  const bool terminal = isatty(STDOUT_FILENO) != 0 && !c.json;
  for (;;) {
    json r;
    if (int e = call(c, "calib.reprocess.status", json::object(), &r); e != 0) return e;
    const json* job = nullptr;
    for (const auto& j : r["jobs"]) {
      if (j.value("job", 0) == job_id) job = &j;
    }
    if (job == nullptr) {
      fmt::print(stderr, "plumbctl: reprocess job {} not found\n", job_id);
      return kExitUsage;
    }
    print_job_progress(*job, terminal);
    const std::string state = job->value("state", "");
    if (state == "done" || state == "failed") {
      if (terminal) fmt::print("\n");
      if (state == "failed") {
        fmt::print(stderr, "plumbctl: reprocess job {} failed: {}\n", job_id, job->value("error", ""));
        return kExitUnavailable;
      }
      return kExitOk;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
}

int run_calib_apply_sessions(const Common& c, const ApplyArgs& a) {
  json p = {{"sensor", a.sensor}, {"sessions", a.sessions}};
  if (!a.model.empty()) p["model"] = a.model;
  if (!a.overrides.empty()) p["overrides"] = a.overrides;
  p["reason"] = a.reason.empty() ? "plumbctl calib apply --session" : a.reason;
  if (!reprocess_param(a, p)) return kExitUsage;
  json r;
  if (int e = call(c, "calib.apply", p, &r); e != 0) return e;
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

struct ReprocessStatusArgs {
  std::string sensor;
  bool follow = false;
};

int run_reprocess_status(const Common& c, const ReprocessStatusArgs& a) {
  json p = json::object();
  if (!a.sensor.empty()) p["sensor"] = a.sensor;
  json r;
  if (int e = call(c, "calib.reprocess.status", p, &r); e != 0) return e;
  if (a.follow) {
    std::int64_t last = 0;
    for (const auto& j : r["jobs"]) last = j.value("job", std::int64_t{0});
    if (last == 0) {
      fmt::print("no reprocess job\n");
      return kExitOk;
    }
    return follow_reprocess(c, last);
  }
  if (c.json) {
    print_json(r);
    return kExitOk;
  }
  fmt::print("{:>4} {:<14} {:>6} {:<8} {:>7} {:>10} {:>10}  {:<20}  {}\n", "JOB", "SENSOR", "CALIB",
             "STATE", "DONE%", "DONE", "TOTAL", time_heading("FROM"), "ERROR");
  for (const auto& j : r["jobs"]) {
    fmt::print("{:>4} {:<14} {:>6} {:<8} {:>6.1f}% {:>10} {:>10}  {:<20}  {}\n", j.value("job", 0),
               j.value("sensor", ""), j.value("calibration_id", 0), j.value("state", ""),
               j.value("fraction", 0.0) * 100.0, j.value("done", 0), j.value("total", 0),
               local_of(j["from_utc_ns"]), j.value("error", ""));
  }
  return kExitOk;
}

}  // namespace

int daemon_call(const std::string& socket, const std::string& method,
                const nlohmann::ordered_json& params, nlohmann::ordered_json* result) {
  Common c;
  c.socket = socket;
  return call(c, method, params, result);
}

void register_daemon(CLI::App& app, int* exit_code) {
  const char* footer =
      "Talks to plumbd over its socket. Exit codes: 0 ok, 2 usage or unknown sensor, 3 "
      "unreadable or rejected calibration file, 5 plumbd not running or unavailable, 6 "
      "permission denied, 70 protocol error.";
  auto common = std::make_shared<Common>();

  auto* status = app.add_subcommand("status", "plumbd's health: sensors, storage, threads\n  e.g. plumbctl status --json");
  add_common(status, *common);
  status->callback([common, exit_code] { *exit_code = run_status(*common); });

  auto* sensors = app.add_subcommand("sensors", "every configured sensor and its state\n  e.g. plumbctl sensors --local");
  add_common(sensors, *common);
  sensors->callback([common, exit_code] { *exit_code = run_sensors(*common); });

  auto latest_sensor = std::make_shared<std::string>();
  auto* latest = app.add_subcommand(
      "latest", "the latest sample of each sensor (raw and corrected)\n  e.g. plumbctl latest L1-wit --csv");
  latest->add_option("SENSOR", *latest_sensor, "only this sensor");
  add_common(latest, *common);
  latest->add_flag("--csv", common->csv, "CSV (columns as plumbctl export)")
      ->excludes(latest->get_option("--json"));
  latest->callback([common, latest_sensor, exit_code] { *exit_code = run_latest(*common, *latest_sensor); });

  auto ta = std::make_shared<TowerArgs>();
  auto* tower = app.add_subcommand(
      "tower", "per-level tilt and top displacement now (and the change since a reference)\n"
               "  e.g. plumbctl tower --since reference");
  tower->add_option("--since", ta->since,
                    "also the change since TIME (forms as for history --from) or since the stored "
                    "reference: --since reference");
  add_common(tower, *common);
  auto set_time = std::make_shared<std::string>();
  auto* set_ref = tower->add_subcommand(
      "set-reference",
      "store the tower's reference epoch: now, or the stored values nearest TIME (admin)\n"
      "  e.g. plumbctl tower set-reference \"2026-12-01 12:00\"");
  set_ref->add_option("TIME", *set_time, "the epoch (forms as for history --from); default now");
  add_common(set_ref, *common);
  set_ref->callback(
      [common, set_time, exit_code] { *exit_code = run_tower_set_reference(*common, *set_time); });
  auto tha = std::make_shared<TowerHistoryArgs>();
  auto* tower_hist = tower->add_subcommand(
      "history", "the change since the reference over a time span, from the stored tower values\n"
                 "  e.g. plumbctl tower history --from -7d --csv");
  tower_hist->add_option("--from", tha->from, "start (forms as for history; default -1d)");
  tower_hist->add_option("--to", tha->to, "end (default now)");
  tower_hist->add_option("--since", tha->since, "reference (default) or a TIME");
  tower_hist->add_option("--points", tha->points, "about this many points (default 1000)")
      ->check(CLI::Range(1, 100000));
  auto* tcsv = tower_hist->add_flag("--csv", tha->csv, "CSV, one line per point and level");
  add_common(tower_hist, *common);
  tcsv->excludes(tower_hist->get_option("--json"));
  tower_hist->callback([common, tha, exit_code] { *exit_code = run_tower_history(*common, *tha); });
  tower->callback([tower, common, ta, exit_code] {
    if (!tower->get_subcommands().empty()) return;  // set-reference or history ran
    *exit_code = run_tower(*common, *ta);
  });

  auto wa = std::make_shared<WatchArgs>();
  auto* watch = app.add_subcommand(
      "watch",
      "live corrected readings until interrupted; readings from before it began marked stale\n"
      "  e.g. plumbctl watch --sensor L1-wit --count 10");
  watch->add_option("--sensor", wa->sensor, "only this sensor");
  watch->add_option("--count", wa->count, "stop after N fresh readings (stale ones not counted)")
      ->check(CLI::NonNegativeNumber);
  add_common(watch, *common);
  watch->callback([common, wa, exit_code] { *exit_code = run_watch(*common, *wa); });

  auto ha = std::make_shared<HistoryArgs>();
  auto* history = app.add_subcommand(
      "history",
      "a sensor's tilt over a time span, as N points; the first starts at the span's first "
      "sample\n  e.g. plumbctl history L1-wit --from \"2026-12-17 21:40\" --to now --points 50 --csv");
  history->add_option("SENSOR", ha->sensor, "sensor id")->required();
  history->add_option("--from", ha->from, "start (default -1d); TIME: " + time_forms_help());
  history->add_option("--to", ha->to, "end (same forms; default now)");
  history->add_option("--points", ha->points, "about this many points (default 1000)")->check(CLI::Range(1, 100000));
  history->add_flag("--raw", ha->raw, "raw device axes x_deg/y_deg instead of corrected xt_deg/yt_deg");
  auto* csv = history->add_flag(
      "--csv", ha->csv,
      "CSV: utc (RFC 3339 UTC, ms), utc_ns, sensor, calibration_id (2+3: mixed), count, ...");
  add_common(history, *common);
  csv->excludes(history->get_option("--json"));
  history->callback([common, ha, exit_code] { *exit_code = run_history(*common, *ha); });

  auto ea = std::make_shared<EventArgs>();
  auto* events = app.add_subcommand(
      "events", "sensor state changes, calibrations, reloads, faults\n  e.g. plumbctl events --from -1d --kind reload --csv");
  events->add_option("--sensor", ea->sensor, "only this sensor");
  events->add_option("--kind", ea->kinds, "only these kinds (sensor_state, calibration_change, reload, access_denied, ...)");
  events->add_option("--from", ea->from, "start (forms as for history)");
  events->add_option("--to", ea->to, "end");
  events->add_option("--limit", ea->limit, "the most recent N (default 100)")->check(CLI::Range(1, 10000));
  add_common(events, *common);
  events->add_flag("--csv", common->csv, "CSV: utc, utc_ns, id, kind, sensor, detail, stored")
      ->excludes(events->get_option("--json"));
  events->callback([common, ea, exit_code] { *exit_code = run_events(*common, *ea); });

  auto* reload = app.add_subcommand("reload", "make plumbd re-read its configuration (admin)\n  e.g. plumbctl reload");
  add_common(reload, *common);
  reload->callback([common, exit_code] { *exit_code = run_reload(*common); });

  for (auto* cmd :
       {status, sensors, latest, tower, watch, history, events, reload, set_ref, tower_hist})
    cmd->footer(footer);
  watch->footer(std::string("The first line of a sensor may be its latest reading from before "
                            "the watch began (a sensor that stopped answering keeps it): it is "
                            "marked [stale: taken AGE before the watch began] (JSON: \"stale\": "
                            "true, \"age_s\") and not counted by --count.\n") +
                footer);

  // calib show|history|apply|rollback join `calib solve` (calib_cmd.cpp) in one group.
  CLI::App* cal = nullptr;
  try {
    cal = app.get_subcommand("calib");
  } catch (const CLI::OptionNotFound&) {
    cal = app.add_subcommand("calib", "inclinometer calibration");
    cal->require_subcommand(1);
  }
  auto cs = std::make_shared<std::string>();
  auto* show = cal->add_subcommand("show", "the active calibration of each sensor (plumbd)\n  e.g. plumbctl calib show L1-wit");
  show->add_option("SENSOR", *cs, "only this sensor");
  add_common(show, *common);
  show->callback([common, cs, exit_code] { *exit_code = run_calib_show(*common, *cs); });

  auto* hist = cal->add_subcommand(
      "history", "every calibration and activation of a sensor (plumbd)\n  e.g. plumbctl calib history L1-wit --csv");
  hist->add_option("SENSOR", *cs, "only this sensor");
  add_common(hist, *common);
  hist->add_flag("--csv", common->csv,
                 "CSV: record (calibration|activation), sensor, calibration_id, utc, utc_ns, by, "
                 "model, parameters, reason")
      ->excludes(hist->get_option("--json"));
  hist->callback([common, cs, exit_code] { *exit_code = run_calib_history(*common, *cs); });

  auto aa = std::make_shared<ApplyArgs>();
  auto* apply = cal->add_subcommand(
      "apply", "store and activate a calibration document (plumbd, admin)\n  e.g. plumbctl calib apply L1-wit --file solve.json");
  apply->add_option("SENSOR", aa->sensor, "sensor id")->required();
  auto* apply_file =
      apply->add_option("--file,-f", aa->file, "calib solve --json output, or an exported calibration");
  auto* apply_session = apply->add_option(
      "--session", aa->sessions, "solve from these sessions on plumbd (repeatable; provenance)");
  apply_file->excludes(apply_session);
  apply->add_option("--override", aa->overrides,
                    "accept a failed quality gate by name (recorded with the calibration)");
  apply->add_option("--reprocess-from", aa->reprocess_from,
                    "then re-correct stored samples from TIME (forms as for history) or 'all'");
  apply->add_flag("--no-wait", aa->no_wait, "do not follow the reprocess job's progress");
  apply->add_option("--model", aa->model, "additive or mounting (default: the document's recommendation)")
      ->check(CLI::IsMember({"additive", "mounting"}));
  apply->add_option("--reason", aa->reason, "recorded with the activation");
  add_common(apply, *common);
  apply->callback([common, aa, exit_code] { *exit_code = run_calib_apply(*common, *aa); });

  auto rollback_to = std::make_shared<std::string>();
  auto* rollback = cal->add_subcommand(
      "rollback", "step back one calibration in the sensor's history, or --to one (plumbd, admin)\n"
                  "  e.g. plumbctl calib rollback L1-wit --to 3");
  rollback->add_option("SENSOR", *cs, "sensor id")->required();
  rollback->add_option("--to", *rollback_to,
                       "activate this calibration id (calib history), or 'none' for no calibration");
  add_common(rollback, *common);
  rollback->callback([common, cs, rollback_to, exit_code] {
    *exit_code = run_calib_rollback(*common, *cs, *rollback_to);
  });
  for (auto* cmd : {show, hist, apply, rollback}) cmd->footer(footer);

  // calib session start|mark|stop|add|show|list and calib reprocess-status.
  auto* session = cal->add_subcommand("session", "field calibration sessions on plumbd");
  session->require_subcommand(1);
  auto ssa = std::make_shared<SessionStartArgs>();
  auto* s_start = session->add_subcommand(
      "start", "open a session: keep SENSOR's full-rate readings (admin)\n"
               "  e.g. plumbctl calib session start L2-jy --label \"tower A, level 2\"");
  s_start->add_option("SENSOR", ssa->sensor, "sensor id")->required();
  s_start->add_option("--label", ssa->label, "free text (site, technician, ...)");
  add_common(s_start, *common);
  s_start->callback([common, ssa, exit_code] { *exit_code = run_session_start(*common, *ssa); });

  auto sia = std::make_shared<SessionIdArgs>();
  auto* s_mark = session->add_subcommand(
      "mark", "record a pointing epoch: one per platform position (admin)\n"
              "  e.g. plumbctl calib session mark 3 --note \"position 1\"");
  s_mark->add_option("ID", sia->session, "session id")->required();
  s_mark->add_option("--note", sia->note, "free text for this position");
  add_common(s_mark, *common);
  s_mark->callback([common, sia, exit_code] { *exit_code = run_session_mark(*common, *sia); });

  auto* s_stop = session->add_subcommand("stop", "close a session (admin)\n  e.g. plumbctl calib session stop 3");
  s_stop->add_option("ID", sia->session, "session id")->required();
  add_common(s_stop, *common);
  s_stop->callback([common, sia, exit_code] { *exit_code = run_session_stop(*common, *sia); });

  auto saa = std::make_shared<SessionAddArgs>();
  auto* s_add = session->add_subcommand(
      "add", "send the total station's job file; plumbd computes the per-position table (admin)\n"
             "  e.g. plumbctl calib session add 3 JOB.GSI --layout layout.csv");
  s_add->add_option("ID", saa->session, "session id")->required();
  s_add->add_option("FILE", saa->file, "GSI-8/16 or CSV observation file")->required();
  s_add->add_option("--format", saa->format, "gsi or csv (default: from the file)")
      ->check(CLI::IsMember({"gsi", "csv"}));
  s_add->add_option("--layout", saa->layout, "prism layout file: least-squares fit instead of three prisms");
  s_add->add_option("--omega", saa->omega_deg, "circle orientation [deg] (only alpha depends on it)");
  s_add->add_option("--window", saa->window_s,
                    "settled window [s] before each mark (default 60; docs/calibration.md §4)")
      ->check(CLI::PositiveNumber);
  s_add->add_option("--group-gap", saa->group_gap_s,
                    "file times: a gap above this [s] starts a position (default 120)")
      ->check(CLI::PositiveNumber);
  add_common(s_add, *common);
  s_add->callback([common, saa, exit_code] { *exit_code = run_session_add(*common, *saa); });

  auto sha = std::make_shared<SessionShowArgs>();
  auto* s_show = session->add_subcommand(
      "show", "a session's marks, files and per-position table\n  e.g. plumbctl calib session show 3 --csv");
  s_show->add_option("ID", sha->session, "session id")->required();
  add_common(s_show, *common);
  s_show->add_flag("--csv", sha->csv, "exactly the CSV 'plumbctl calib solve FILE' reads")
      ->excludes(s_show->get_option("--json"));
  s_show->callback([common, sha, exit_code] { *exit_code = run_session_show(*common, *sha); });

  auto sls = std::make_shared<std::string>();
  auto* s_list = session->add_subcommand("list", "every session (of one sensor)\n  e.g. plumbctl calib session list L2-jy");
  s_list->add_option("SENSOR", *sls, "only this sensor");
  add_common(s_list, *common);
  s_list->callback([common, sls, exit_code] { *exit_code = run_session_list(*common, *sls); });

  auto rsa = std::make_shared<ReprocessStatusArgs>();
  auto* reproc = cal->add_subcommand(
      "reprocess-status", "background re-correction jobs (calib apply --reprocess-from)\n"
                          "  e.g. plumbctl calib reprocess-status L2-jy --follow");
  reproc->add_option("SENSOR", rsa->sensor, "only this sensor");
  reproc->add_flag("--follow", rsa->follow, "follow the latest job until it ends (bar or JSON lines)");
  add_common(reproc, *common);
  reproc->callback([common, rsa, exit_code] { *exit_code = run_reprocess_status(*common, *rsa); });
  for (auto* cmd : {s_start, s_mark, s_stop, s_add, s_show, s_list, reproc}) cmd->footer(footer);
}

}  // namespace plumbctl
