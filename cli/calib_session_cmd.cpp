// SPDX-License-Identifier: Apache-2.0
// plumbctl calib session start, mark, stop, add, show and list: a field calibration on
// plumbd, position by position, with the total station's job file (docs/protocol.md
// "Calibration sessions", docs/calibration.md).
#include <fmt/format.h>

#include <CLI/CLI.hpp>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <string_view>

#include "commands.hpp"
#include "daemon_call.hpp"
#include "daemon_commands.hpp"
#include "plumb/digest.hpp"
#include "plumb/protocol/vocabulary.hpp"
#include "time_args.hpp"

namespace plumbctl {
namespace {

using json = nlohmann::ordered_json;
using plumb::protocol::Method;

std::string session_line(const json& s) {
  return fmt::format(
      "session {} of sensor {} ({}), started {}{}{}", s.value("session", 0), s.value("sensor", ""),
      s.value("state", ""), local_of(s["start_utc_ns"]),
      s["end_utc_ns"].is_number() ? ", stopped " + local_of(s["end_utc_ns"]) : "",
      s.value("label", "").empty() ? "" : ", label \"" + s.value("label", "") + "\"");
}

struct SessionStartArgs {
  std::string sensor;
  std::string label;
};

int run_session_start(const DaemonArgs& c, const SessionStartArgs& a) {
  json p = {{"sensor", a.sensor}};
  if (!a.label.empty()) p["label"] = a.label;
  json r;
  if (int e = call_daemon(c, Method::calib_session_start, p, &r); e != 0) return e;
  if (c.json) {
    print_json(r);
    return kExitOk;
  }
  fmt::print("{}\n", session_line(r));
  fmt::print(
      "next: tilt the platform, let it settle, observe the prisms, then "
      "'plumbctl calib session mark {}'\n",
      r.value("session", 0));
  return kExitOk;
}

struct SessionIdArgs {
  std::int64_t session = 0;
  std::string note;
};

int run_session_mark(const DaemonArgs& c, const SessionIdArgs& a) {
  json p = {{"session", a.session}};
  if (!a.note.empty()) p["note"] = a.note;
  json r;
  if (int e = call_daemon(c, Method::calib_session_mark, p, &r); e != 0) return e;
  if (c.json) {
    print_json(r);
    return kExitOk;
  }
  fmt::print("session {}: position {} marked at {}\n", a.session, r.value("mark", 0),
             local_of(r["utc_ns"]));
  return kExitOk;
}

int run_session_stop(const DaemonArgs& c, const SessionIdArgs& a) {
  json r;
  if (int e = call_daemon(c, Method::calib_session_stop, {{"session", a.session}}, &r); e != 0)
    return e;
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

int run_session_add(const DaemonArgs& c, const SessionAddArgs& a) {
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
      layout.push_back(
          {{"prism", lp.prism}, {"n_m", lp.p_m[0]}, {"e_m", lp.p_m[1]}, {"u_m", lp.p_m[2]}});
  }
  // In chunks of 32 KiB (docs/protocol.md calib.session.upload): a request line is bounded
  // by 64 KiB, real job files are not.
  constexpr std::size_t kChunk = plumb::protocol::kMaxUploadChunkBytes;
  std::string upload;
  std::size_t offset = 0;
  do {
    const std::string_view chunk = std::string_view(*bytes).substr(offset, kChunk);
    json p = {{"session", a.session}, {"offset", offset}, {"data", plumb::base64_encode(chunk)}};
    if (!upload.empty()) p["upload"] = upload;
    json r;
    if (int e = call_daemon(c, Method::calib_session_upload, p, &r); e != 0) return e;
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
  if (int e = call_daemon(c, Method::calib_session_add, p, &r); e != 0) return e;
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

int run_session_show(const DaemonArgs& c, const SessionShowArgs& a) {
  json r;
  if (int e = call_daemon(c, Method::calib_session_show, {{"session", a.session}}, &r); e != 0)
    return e;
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

int run_session_list(const DaemonArgs& c, const std::string& sensor) {
  json p = json::object();
  if (!sensor.empty()) p["sensor"] = sensor;
  json r;
  if (int e = call_daemon(c, Method::calib_session_list, p, &r); e != 0) return e;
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

}  // namespace

void add_calib_session_commands(CLI::App& calib, const DaemonGroup& g) {
  auto* session = calib.add_subcommand("session", "field calibration sessions on plumbd");
  session->require_subcommand(1);
  auto ssa = std::make_shared<SessionStartArgs>();
  auto* s_start = session->add_subcommand(
      "start",
      "open a session: keep SENSOR's full-rate readings (admin)\n"
      "  e.g. plumbctl calib session start L2-jy --label \"tower A, level 2\"");
  s_start->add_option("SENSOR", ssa->sensor, "sensor id")->required();
  s_start->add_option("--label", ssa->label, "free text (site, technician, ...)");
  add_daemon_options(s_start, *g.args);
  s_start->callback([a = g.args, ssa, code = g.exit_code] { *code = run_session_start(*a, *ssa); });

  auto sia = std::make_shared<SessionIdArgs>();
  auto* s_mark =
      session->add_subcommand("mark",
                              "record a pointing epoch: one per platform position (admin)\n"
                              "  e.g. plumbctl calib session mark 3 --note \"position 1\"");
  s_mark->add_option("ID", sia->session, "session id")->required();
  s_mark->add_option("--note", sia->note, "free text for this position");
  add_daemon_options(s_mark, *g.args);
  s_mark->callback([a = g.args, sia, code = g.exit_code] { *code = run_session_mark(*a, *sia); });

  auto* s_stop = session->add_subcommand(
      "stop", "close a session (admin)\n  e.g. plumbctl calib session stop 3");
  s_stop->add_option("ID", sia->session, "session id")->required();
  add_daemon_options(s_stop, *g.args);
  s_stop->callback([a = g.args, sia, code = g.exit_code] { *code = run_session_stop(*a, *sia); });

  auto saa = std::make_shared<SessionAddArgs>();
  auto* s_add = session->add_subcommand(
      "add",
      "send the total station's job file; plumbd computes the per-position table (admin)\n"
      "  e.g. plumbctl calib session add 3 JOB.GSI --layout layout.csv");
  s_add->add_option("ID", saa->session, "session id")->required();
  s_add->add_option("FILE", saa->file, "GSI-8/16 or CSV observation file")->required();
  s_add->add_option("--format", saa->format, "gsi or csv (default: from the file)")
      ->check(CLI::IsMember({"gsi", "csv"}));
  s_add->add_option("--layout", saa->layout,
                    "prism layout file: least-squares fit instead of three prisms");
  s_add->add_option("--omega", saa->omega_deg,
                    "circle orientation [deg] (only alpha depends on it)");
  s_add
      ->add_option("--window", saa->window_s,
                   "settled window [s] before each mark (default 60; docs/calibration.md §4)")
      ->check(CLI::PositiveNumber);
  s_add
      ->add_option("--group-gap", saa->group_gap_s,
                   "file times: a gap above this [s] starts a position (default 120)")
      ->check(CLI::PositiveNumber);
  add_daemon_options(s_add, *g.args);
  s_add->callback([a = g.args, saa, code = g.exit_code] { *code = run_session_add(*a, *saa); });

  auto sha = std::make_shared<SessionShowArgs>();
  auto* s_show = session->add_subcommand("show",
                                         "a session's marks, files and per-position table\n  e.g. "
                                         "plumbctl calib session show 3 --csv");
  s_show->add_option("ID", sha->session, "session id")->required();
  add_daemon_options(s_show, *g.args);
  s_show->add_flag("--csv", sha->csv, "exactly the CSV 'plumbctl calib solve FILE' reads")
      ->excludes(s_show->get_option("--json"));
  s_show->callback([a = g.args, sha, code = g.exit_code] { *code = run_session_show(*a, *sha); });

  auto sls = std::make_shared<std::string>();
  auto* s_list = session->add_subcommand(
      "list", "every session (of one sensor)\n  e.g. plumbctl calib session list L2-jy");
  s_list->add_option("SENSOR", *sls, "only this sensor");
  add_daemon_options(s_list, *g.args);
  s_list->callback([a = g.args, sls, code = g.exit_code] { *code = run_session_list(*a, *sls); });

  for (auto* cmd : {s_start, s_mark, s_stop, s_add, s_show, s_list}) cmd->footer(g.footer);
}

}  // namespace plumbctl
