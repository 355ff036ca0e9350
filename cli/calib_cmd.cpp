// SPDX-License-Identifier: Apache-2.0
// plumbctl calib: inclinometer calibration from session pairs (additive and mounting models).
//
//   plumbctl calib solve FILE [--json|--csv] [--mad-factor K] [--alpha P]
//
// FILE: CSV `session,measured_pitch_deg,measured_roll_deg,geodetic_pitch_deg,geodetic_roll_deg`
// with optional geodetic_pitch_sigma_deg, geodetic_roll_sigma_deg, measured_pitch_std_deg,
// measured_roll_std_deg. Pitch/roll are the paper's beta/gamma (docs/conventions.md §3-§4);
// corrections are ADDED to readings (§6). The models, the outlier rule, the F-test and the
// yaw-estimability rule are defined in model/include/plumb/model/calibration.hpp.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <cmath>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "calib/solve_report.hpp"
#include "commands.hpp"
#include "csv.hpp"
#include "daemon_call.hpp"
#include "plumb/model/calibration.hpp"
#include "plumb/protocol/calibration_document.hpp"
#include "plumb/result.hpp"

namespace plumbctl {
namespace {

namespace pm = plumb::model;
using json = nlohmann::ordered_json;
using plumb::protocol::Method;

struct SolveArgs {
  std::string file;
  std::string sensor;                 // --sensor: solve from plumbd's sessions instead of FILE
  std::vector<std::int64_t> session;  // --session (repeatable; default: all with a file)
  std::string socket;
  bool json = false;
  bool csv = false;
  double mad_factor = pm::EstimatorOptions{}.mad_factor;
  double alpha = pm::EstimatorOptions{}.significance_level;
};

// Reads the sessions CSV; every error names FILE:LINE:COL.
plumb::Result<std::vector<pm::CalibrationSession>> load_sessions(const std::string& path) {
  auto table = read_csv_file(path);
  if (!table) return plumb::unexpected(std::move(table).error());
  const CsvTable& t = *table;
  const char* const required[] = {"session", "measured_pitch_deg", "measured_roll_deg",
                                  "geodetic_pitch_deg", "geodetic_roll_deg"};
  std::size_t col[5] = {};
  for (int k = 0; k < 5; ++k) {
    auto c = require_column(t, {required[k]});
    if (!c) return plumb::unexpected(std::move(c).error());
    col[k] = *c;
  }
  const char* const optional_names[] = {"measured_pitch_std_deg", "measured_roll_std_deg",
                                        "geodetic_pitch_sigma_deg", "geodetic_roll_sigma_deg"};
  std::optional<std::size_t> opt_col[4];
  for (int k = 0; k < 4; ++k) opt_col[k] = find_column(t, optional_names[k]);
  const std::optional<std::size_t> temp_col = find_column(t, "temperature_c");

  std::vector<pm::CalibrationSession> out;
  std::set<std::string> ids;
  for (const CsvRow& row : t.rows) {
    pm::CalibrationSession s;
    auto id = cell_text(t, row, col[0]);
    if (!id) return plumb::unexpected(std::move(id).error());
    if (!ids.insert(*id).second)
      return plumb::fail(plumb::Errc::parse_error, fmt::format("{}: session '{}' appears twice",
                                                               cell_location(t, row, col[0]), *id));
    s.id = *id;
    double* const dst[4] = {&s.measured_pitch_deg, &s.measured_roll_deg, &s.geodetic_pitch_deg,
                            &s.geodetic_roll_deg};
    for (int k = 0; k < 4; ++k) {
      auto v = cell_double(t, row, col[k + 1]);
      if (!v) return plumb::unexpected(std::move(v).error());
      if (std::fabs(*v) >= 60.0)
        return plumb::fail(
            plumb::Errc::parse_error,
            fmt::format("{}: column '{}': {} deg is not a platform tilt (|x| < 60)",
                        cell_location(t, row, col[k + 1]), required[k + 1], row.cells[col[k + 1]]));
      *dst[k] = *v;
    }
    std::optional<double>* const odst[4] = {&s.measured_pitch_std_deg, &s.measured_roll_std_deg,
                                            &s.geodetic_pitch_sigma_deg,
                                            &s.geodetic_roll_sigma_deg};
    for (int k = 0; k < 4; ++k) {
      if (!opt_col[k]) continue;
      auto v = cell_double(t, row, *opt_col[k]);
      if (!v) return plumb::unexpected(std::move(v).error());
      if (*v < 0)
        return plumb::fail(plumb::Errc::parse_error,
                           fmt::format("{}: column '{}': a sigma cannot be negative, got {}",
                                       cell_location(t, row, *opt_col[k]), optional_names[k],
                                       row.cells[*opt_col[k]]));
      *odst[k] = *v;
    }
    if (temp_col && *temp_col < row.cells.size() && !row.cells[*temp_col].empty()) {
      auto v = cell_double(t, row, *temp_col);
      if (!v) return plumb::unexpected(std::move(v).error());
      if (*v < -80.0 || *v > 120.0)
        return plumb::fail(plumb::Errc::parse_error,
                           fmt::format("{}: column 'temperature_c': {} deg C is not a sensor "
                                       "temperature (-80 .. 120)",
                                       cell_location(t, row, *temp_col), row.cells[*temp_col]));
      s.temperature_c = *v;
    }
    out.push_back(std::move(s));
  }
  return out;
}

// The position pairs of plumbd's sessions (calib.solve, docs/protocol.md), as the rows the
// FILE form reads; *details = the daemon's "sessions" array (pairing details).
plumb::Result<std::vector<pm::CalibrationSession>> daemon_sessions(const SolveArgs& a,
                                                                   json* details, int* exit_code) {
  json p = {{"sensor", a.sensor}};
  if (!a.session.empty()) p["sessions"] = a.session;
  json r;
  *exit_code = daemon_call(a.socket, Method::calib_solve, p, &r);
  if (*exit_code != 0) return plumb::fail(plumb::Errc::unsupported, "");
  *details = r["sessions"];
  return sessions_from_pairs(r["pairs"]);
}

int run_solve(const SolveArgs& a) {
  if (a.sensor.empty() == a.file.empty()) {
    spdlog::error("calib solve: give FILE (offline) or --sensor SENSOR (plumbd's sessions)");
    return kExitUsage;
  }
  json details;
  int daemon_exit = 0;
  const std::string source = a.sensor.empty() ? a.file : "plumbd sensor " + a.sensor;
  auto sessions =
      a.sensor.empty() ? load_sessions(a.file) : daemon_sessions(a, &details, &daemon_exit);
  if (daemon_exit != 0) return daemon_exit;
  if (!sessions) {
    spdlog::error("{}", sessions.error().message);
    return kExitInput;
  }
  if (sessions->size() < 2) {
    spdlog::error("{}: {} session(s): a calibration needs at least 2 (3 for the yaw)", source,
                  sessions->size());
    return kExitCompute;
  }
  pm::EstimatorOptions o;
  o.mad_factor = a.mad_factor;
  o.significance_level = a.alpha;
  auto rep = pm::estimate_calibration(*sessions, o);
  if (!rep) {
    spdlog::error("{}: {} ({})", source, rep.error().message, plumb::to_string(rep.error().code));
    return rep.error().code == plumb::Errc::invalid_argument ? kExitInput : kExitCompute;
  }
  if (a.json) {
    json j = report_json(source, *sessions, *rep, o);
    if (!a.sensor.empty()) j["sessions"] = details;  // pairing details (docs/protocol.md)
    fmt::print("{}\n", j.dump(2));
  } else if (a.csv) {
    print_csv(*sessions, *rep);
  } else {
    print_table(source, *sessions, *rep, o);
  }
  return kExitOk;
}

}  // namespace

plumb::Result<std::vector<pm::CalibrationSession>> load_calibration_sessions(
    const std::string& path) {
  return load_sessions(path);
}

std::vector<pm::CalibrationSession> sessions_from_pairs(const nlohmann::ordered_json& pairs) {
  std::vector<pm::CalibrationSession> out;
  auto opt = [](const json& v) {
    return v.is_number() ? std::optional<double>(v.get<double>()) : std::nullopt;
  };
  for (const auto& q : pairs) {
    pm::CalibrationSession s;
    s.id = q.value("session", "");
    s.measured_pitch_deg = q.value("measured_pitch_deg", 0.0);
    s.measured_roll_deg = q.value("measured_roll_deg", 0.0);
    s.geodetic_pitch_deg = q.value("geodetic_pitch_deg", 0.0);
    s.geodetic_roll_deg = q.value("geodetic_roll_deg", 0.0);
    s.measured_pitch_std_deg = opt(q.value("measured_pitch_std_deg", json()));
    s.measured_roll_std_deg = opt(q.value("measured_roll_std_deg", json()));
    s.geodetic_pitch_sigma_deg = opt(q.value("geodetic_pitch_sigma_deg", json()));
    s.geodetic_roll_sigma_deg = opt(q.value("geodetic_roll_sigma_deg", json()));
    // As the FILE form reads the CSV's temperature_c column (calib session show --csv).
    s.temperature_c = opt(q.value("temperature_c", json()));
    out.push_back(std::move(s));
  }
  return out;
}

void register_calib(CLI::App& app, int* exit_code) {
  CLI::App* cal = app.add_subcommand("calib", "inclinometer calibration from geodetic sessions");
  cal->require_subcommand(1);
  auto sa = std::make_shared<SolveArgs>();
  CLI::App* solve = cal->add_subcommand(
      "solve",
      "additive and mounting models, per-session residuals and a recommendation\n"
      "  e.g. plumbctl calib solve examples/calib/table1.csv --json > solve.json");
  solve->add_option("FILE", sa->file, "sessions CSV (offline)");
  solve->add_option("--sensor", sa->sensor, "solve from plumbd's sessions of this sensor instead");
  solve->add_option("--session", sa->session, "only these sessions (repeatable; with --sensor)");
  solve->add_option("--socket", sa->socket, "plumbd's socket (with --sensor)");
  auto* json_flag = solve->add_flag("--json", sa->json, "JSON output");
  auto* csv_flag = solve->add_flag("--csv", sa->csv, "CSV residual table (summary in # lines)");
  json_flag->excludes(csv_flag);
  solve
      ->add_option("--mad-factor", sa->mad_factor,
                   "outlier screen: robust z above this (default 5; calibration.hpp says why)")
      ->check(CLI::PositiveNumber);
  solve->add_option("--alpha", sa->alpha, "significance level of the yaw F-test (default 0.05)")
      ->check(CLI::Range(1e-6, 0.5));
  solve->footer(
      "FILE columns (header line, any order, '#' comments):\n"
      "  session                                    label\n"
      "  measured_pitch_deg, measured_roll_deg      inclinometer, session mean (beta/gamma)\n"
      "  geodetic_pitch_deg, geodetic_roll_deg      total station (plumbctl geodesy attitude)\n"
      "  optional: measured_pitch_std_deg, measured_roll_std_deg, geodetic_pitch_sigma_deg,\n"
      "            geodetic_roll_sigma_deg (1-sigma; weights 1/(sigma_g^2 + std_m^2)),\n"
      "            temperature_c (session mean; temperature coefficients, docs/calibration.md)\n"
      "Exit codes: 0 ok, 2 usage, 3 input file unreadable/malformed (FILE:LINE:COL),\n"
      "4 computation impossible (fewer than 2 sessions).");
  solve->callback([sa, exit_code] { *exit_code = run_solve(*sa); });
}

}  // namespace plumbctl
