// SPDX-License-Identifier: Apache-2.0
// plumbctl geodesy: platform attitude from total-station observations, and the survey planner.
//
//   plumbctl geodesy attitude FILE [--omega DEG] [--layout FILE] [--json|--csv] ...
//   plumbctl geodesy plan [--distance M ...] [--spacing M ...] [--target-deg X] [--json]
//   plumbctl geodesy observations FILE [--format auto|gsi|csv] [--json]
//
// Signs and frames: docs/conventions.md §2-3 (beta > 0 when P2 is lower, gamma > 0 when the
// +E_PT end is higher; aerospace pitch = -beta, roll = -gamma). Maths: plumb::model (geometry.hpp,
// attitude.hpp, rigid_fit.hpp, precision.hpp, plan.hpp), formulas cited there.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <ctime>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "commands.hpp"
#include "csv.hpp"
#include "plumb/model/attitude.hpp"
#include "plumb/model/field_session.hpp"
#include "plumb/model/geometry.hpp"
#include "plumb/model/gsi.hpp"
#include "plumb/model/observation.hpp"
#include "plumb/model/plan.hpp"
#include "plumb/model/precision.hpp"
#include "plumb/model/rigid_fit.hpp"
#include "plumb/result.hpp"
#include "plumb/time.hpp"
#include "plumb/time_text.hpp"
#include "plumb/units.hpp"

namespace plumbctl {
namespace {

namespace pm = plumb::model;
using json = nlohmann::ordered_json;

// ---------------------------------------------------------------------------------------------
// Input files

const char* unit_name(pm::AngleUnit u) {
  switch (u) {
    case pm::AngleUnit::deg:
      return "deg";
    case pm::AngleUnit::gon:
      return "gon";
    case pm::AngleUnit::dms:
      return "dms";
  }
  return "deg";
}

std::optional<pm::AngleUnit> parse_unit(const std::string& s) {
  if (s == "deg") return pm::AngleUnit::deg;
  if (s == "gon") return pm::AngleUnit::gon;
  if (s == "dms") return pm::AngleUnit::dms;
  return std::nullopt;
}

struct AngleColumn {
  std::size_t index = 0;
  pm::AngleUnit unit = pm::AngleUnit::deg;
};

// Finds the column of angle `base` ("hz" or "v"). With --angle-unit U: `base_U`, else `base`.
// Without it: the unit follows the suffix (`base_deg`, `base_gon`, `base_dms`); a plain `base`
// column is degrees.
plumb::Result<AngleColumn> angle_column(const CsvTable& t, const std::string& base,
                                        std::optional<pm::AngleUnit> unit) {
  if (unit) {
    const std::string suffixed = base + "_" + unit_name(*unit);
    auto k = require_column(t, {suffixed, base});
    if (!k) return plumb::unexpected(std::move(k).error());
    return AngleColumn{*k, *unit};
  }
  for (pm::AngleUnit u : {pm::AngleUnit::deg, pm::AngleUnit::gon, pm::AngleUnit::dms}) {
    if (auto k = find_column(t, base + "_" + unit_name(u))) return AngleColumn{*k, u};
  }
  if (auto k = find_column(t, base)) return AngleColumn{*k, pm::AngleUnit::deg};
  return plumb::fail(plumb::Errc::parse_error,
                     fmt::format("{}:{}: the header has no column '{}_deg', '{}_gon', '{}_dms' or "
                                 "'{}'",
                                 t.path, t.header_line, base, base, base, base));
}

// An angle cell converted to degrees, with the DDD.MMSS fields validated.
plumb::Result<double> angle_cell(const CsvTable& t, const CsvRow& row, const AngleColumn& col) {
  auto v = cell_double(t, row, col.index);
  if (!v) return v;
  if (col.unit == pm::AngleUnit::dms) {
    const double a = std::fabs(*v);
    const double deg = std::floor(a + 1e-12);
    const double rest = (a - deg) * 100.0;
    const double min = std::floor(rest + 1e-9);
    const double sec = (rest - min) * 100.0;
    if (min >= 60.0 || sec >= 60.0 + 1e-6) {
      return plumb::fail(
          plumb::Errc::parse_error,
          fmt::format("{}: column '{}': {} is not DDD.MMSS (minutes and seconds "
                      "must be < 60)",
                      cell_location(t, row, col.index), t.header[col.index], row.cells[col.index]));
    }
  }
  const double deg = pm::angle_to_deg(*v, col.unit);
  if (deg < 0.0 || deg >= 360.0) {
    return plumb::fail(
        plumb::Errc::parse_error,
        fmt::format("{}: column '{}': {} is outside [0, 360) deg (400 gon)",
                    cell_location(t, row, col.index), t.header[col.index], row.cells[col.index]));
  }
  return deg;
}

plumb::Result<std::vector<pm::Observation>> load_observations_csv(
    const std::string& path, std::optional<pm::AngleUnit> unit) {
  auto table = read_csv_file(path);
  if (!table) return plumb::unexpected(std::move(table).error());
  const CsvTable& t = *table;
  auto prism_col = require_column(t, {"prism"});
  if (!prism_col) return plumb::unexpected(std::move(prism_col).error());
  auto hz_col = angle_column(t, "hz", unit);
  if (!hz_col) return plumb::unexpected(std::move(hz_col).error());
  auto v_col = angle_column(t, "v", unit);
  if (!v_col) return plumb::unexpected(std::move(v_col).error());
  auto s_col = require_column(t, {"s_m", "s"});
  if (!s_col) return plumb::unexpected(std::move(s_col).error());
  const auto utc_ns_col = find_column(t, "utc_ns");
  const auto time_col = find_column(t, "time_utc");

  std::vector<pm::Observation> out;
  for (const CsvRow& row : t.rows) {
    pm::Observation o;
    auto prism = cell_text(t, row, *prism_col);
    if (!prism) return plumb::unexpected(std::move(prism).error());
    o.prism = *prism;
    auto hz = angle_cell(t, row, *hz_col);
    if (!hz) return plumb::unexpected(std::move(hz).error());
    auto v = angle_cell(t, row, *v_col);
    if (!v) return plumb::unexpected(std::move(v).error());
    auto s = cell_double(t, row, *s_col);
    if (!s) return plumb::unexpected(std::move(s).error());
    if (*s <= 0.0) {
      return plumb::fail(
          plumb::Errc::parse_error,
          fmt::format("{}: column '{}': slope distance must be > 0 m, got {}",
                      cell_location(t, row, *s_col), t.header[*s_col], row.cells[*s_col]));
    }
    o.hz_deg = *hz;
    o.v_deg = *v;
    o.s_m = *s;
    if (utc_ns_col && *utc_ns_col < row.cells.size() && !row.cells[*utc_ns_col].empty()) {
      const std::string& c = row.cells[*utc_ns_col];
      std::int64_t ns = 0;
      const auto [p, ec] = std::from_chars(c.data(), c.data() + c.size(), ns);
      if (ec != std::errc{} || p != c.data() + c.size()) {
        return plumb::fail(plumb::Errc::parse_error,
                           fmt::format("{}: column 'utc_ns': expected an integer, got '{}'",
                                       cell_location(t, row, *utc_ns_col), c));
      }
      o.utc_ns = ns;
    } else if (time_col && *time_col < row.cells.size() && !row.cells[*time_col].empty()) {
      const auto ns = plumb::parse_timestamp(row.cells[*time_col]);
      if (!ns) {
        return plumb::fail(plumb::Errc::parse_error,
                           fmt::format("{}: column 'time_utc': {}",
                                       cell_location(t, row, *time_col), ns.error().message));
      }
      o.utc_ns = *ns;
    }
    out.push_back(std::move(o));
  }
  if (out.empty()) {
    return plumb::fail(plumb::Errc::parse_error, fmt::format("{}: no observations", path));
  }
  return out;
}

// Observations from a file. One entry point per format: CSV today; a Leica GSI reader (model/)
// plugs in here by extension (".gsi") without touching the rest of the command.
// Leica GSI-8/16 (model/gsi.hpp, docs/gsi.md): units are read per word, so --angle-unit does not
// apply. Plain polar blocks carry no time: the observations have none, and we say so.
plumb::Result<std::vector<pm::Observation>> load_observations_gsi(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return plumb::fail(plumb::Errc::io_error, fmt::format("{}: cannot open", path));
  std::stringstream text;
  text << in.rdbuf();
  auto gsi = pm::parse_gsi(text.str());
  if (!gsi) return plumb::fail(plumb::Errc::parse_error, path + ": " + gsi.error().message);
  for (const auto& sk : gsi->skipped)
    spdlog::warn("{}: line {}: block not used: {}", path, sk.line, sk.reason);
  spdlog::info("{}: GSI, {} observations; times: {}", path, gsi->observations.size(),
               gsi->times_decoded    ? "block times decoded (docs/gsi.md §6)"
               : gsi->has_time_words ? "time words present but incomplete, none used"
                                     : "none in the file (plain polar blocks), none used");
  if (gsi->observations.empty())
    return plumb::fail(plumb::Errc::parse_error, fmt::format("{}: no observations", path));
  return pm::observations_of(*gsi);
}

plumb::Result<std::vector<pm::Observation>> load_observations(const std::string& path,
                                                              std::optional<pm::AngleUnit> unit,
                                                              const std::string& format) {
  const bool gsi_ext = path.size() > 4 && (path.compare(path.size() - 4, 4, ".gsi") == 0 ||
                                           path.compare(path.size() - 4, 4, ".GSI") == 0);
  if (format == "gsi" || (format == "auto" && gsi_ext)) return load_observations_gsi(path);
  return load_observations_csv(path, unit);
}

// Layout: CSV `prism,n_m,e_m,u_m` in the platform frame (conventions §3).
plumb::Result<std::vector<pm::LayoutPoint>> load_layout(const std::string& path) {
  auto table = read_csv_file(path);
  if (!table) return plumb::unexpected(std::move(table).error());
  const CsvTable& t = *table;
  std::size_t cols[4] = {};
  const char* const names[4] = {"prism", "n_m", "e_m", "u_m"};
  for (int k = 0; k < 4; ++k) {
    auto c = require_column(t, {names[k]});
    if (!c) return plumb::unexpected(std::move(c).error());
    cols[k] = *c;
  }
  std::vector<pm::LayoutPoint> out;
  for (const CsvRow& row : t.rows) {
    auto prism = cell_text(t, row, cols[0]);
    if (!prism) return plumb::unexpected(std::move(prism).error());
    for (const auto& lp : out) {
      if (lp.prism == *prism) {
        return plumb::fail(plumb::Errc::parse_error,
                           fmt::format("{}: prism '{}' appears twice in the layout",
                                       cell_location(t, row, cols[0]), *prism));
      }
    }
    pm::LayoutPoint lp;
    lp.prism = *prism;
    for (int k = 0; k < 3; ++k) {
      auto v = cell_double(t, row, cols[k + 1]);
      if (!v) return plumb::unexpected(std::move(v).error());
      lp.p_m[static_cast<std::size_t>(k)] = *v;
    }
    out.push_back(std::move(lp));
  }
  return out;
}

int fail_input(const plumb::Error& e) {
  spdlog::error("{}", e.message);
  return kExitInput;
}

int fail_compute(const pm::GeometryError& e) {
  spdlog::error("{} ({})", e.message, pm::to_string(e.code));
  return kExitCompute;
}

// ---------------------------------------------------------------------------------------------
// geodesy attitude

struct AttitudeArgs {
  std::string file;
  double omega_deg = 0.0;
  bool have_omega = false;
  std::string layout;
  bool json = false;
  bool csv = false;
  std::string angle_unit;
  std::string format = "auto";
  pm::InstrumentPrecision precision;
  std::size_t mc_trials = 0;
  std::uint64_t seed = 1;
};

json precision_json(const pm::InstrumentPrecision& p) {
  return {{"angle_arcsec", p.angle_arcsec}, {"dist_mm", p.dist_mm}, {"dist_ppm", p.dist_ppm}};
}

json vec_json(const pm::Vec3& v) { return {{"n_m", v[0]}, {"e_m", v[1]}, {"u_m", v[2]}}; }

int run_attitude(const AttitudeArgs& a) {
  std::optional<pm::AngleUnit> unit;
  if (!a.angle_unit.empty()) unit = parse_unit(a.angle_unit);
  auto obs = load_observations(a.file, unit, a.format);
  if (!obs) return fail_input(obs.error());
  std::optional<std::vector<pm::LayoutPoint>> layout;
  if (!a.layout.empty()) {
    auto l = load_layout(a.layout);
    if (!l) return fail_input(l.error());
    layout = std::move(*l);
  }
  auto reduced = pm::reduce_observations(*obs);
  if (!reduced) return fail_compute(reduced.error());
  const std::optional<double> omega =
      a.have_omega ? std::optional<double>(a.omega_deg) : std::nullopt;

  json out;
  out["method"] = layout ? "least_squares" : "three_prism";
  out["oriented"] = omega.has_value();
  out["alpha_reference"] = omega ? "north" : "circle_zero";
  out["omega_deg"] = omega ? json(*omega) : json(nullptr);
  out["precision"] = precision_json(a.precision);
  out["convention"] =
      "docs/conventions.md s3: beta > 0 when P2 (+N_PT) is lower, gamma > 0 when +E_PT is higher; "
      "aerospace pitch = -beta, roll = -gamma";
  json prisms = json::array();
  for (const auto& r : *reduced) {
    prisms.push_back({{"prism", r.prism},
                      {"hz_deg", r.hz_deg},
                      {"v_deg", r.v_deg},
                      {"s_m", r.s_m},
                      {"n_face1", r.n_face1},
                      {"n_face2", r.n_face2}});
  }
  out["prisms"] = prisms;

  pm::Attitude att;
  pm::AttitudeSigma sig;
  std::optional<pm::ThreePrismSolution> three;
  std::optional<pm::RigidFit> fit;
  if (layout) {
    auto f = pm::fit_rigid(*reduced, *layout, omega, a.precision);
    if (!f) return fail_compute(f.error());
    fit = std::move(*f);
    att = fit->attitude;
    sig = fit->sigma;
    out["sigma_method"] = "least_squares_a_priori";
    out["translation_m"] = vec_json(fit->translation_m);
    out["sigma0"] = fit->sigma0;
    out["redundancy"] = fit->redundancy;
    out["iterations"] = fit->iterations;
    json res = json::array();
    for (const auto& r : fit->residuals) {
      res.push_back({{"prism", r.prism},
                     {"n_m", r.residual_m[0]},
                     {"e_m", r.residual_m[1]},
                     {"u_m", r.residual_m[2]},
                     {"norm_m", r.norm_m},
                     {"normalised", r.normalised}});
    }
    out["residuals"] = res;
    json chk = json::array();
    for (const auto& c : fit->layout_check) {
      chk.push_back({{"from", c.from},
                     {"to", c.to},
                     {"measured_m", c.measured_m},
                     {"layout_m", c.layout_m},
                     {"diff_m", c.diff_m},
                     {"sigma_m", c.sigma_m},
                     {"ok", c.ok}});
    }
    out["layout_check"] = chk;
    out["layout_ok"] = fit->layout_ok;
  } else {
    auto s = pm::solve_attitude(*reduced, omega, a.precision);
    if (!s) return fail_compute(s.error());
    three = *s;
    att = s->attitude;
    auto p = pm::propagate_first_order(*reduced, omega, a.precision);
    if (!p) return fail_compute(p.error());
    sig = *p;
    out["sigma_method"] = "first_order";
    out["s12_m"] = s->s12_m;
    out["s13_m"] = s->s13_m;
    out["theta_deg"] = s->theta_deg;
    out["x_p1_m"] = vec_json(s->x_p1_m);
    out["eq9_control"] =
        "identity (S13, theta come from the same observations; docs/geodesy.md erratum 10): use "
        "--layout for a real check";
  }
  out["alpha_deg"] = att.alpha_deg;
  out["beta_deg"] = att.beta_deg;
  out["gamma_deg"] = att.gamma_deg;
  out["sigma"] = {
      {"alpha_deg", sig.alpha_deg}, {"beta_deg", sig.beta_deg}, {"gamma_deg", sig.gamma_deg}};
  json cov = json::array();
  for (const auto& row : sig.covariance_deg2) cov.push_back({row[0], row[1], row[2]});
  out["covariance_deg2"] = cov;

  std::optional<pm::MonteCarloResult> mc;
  if (a.mc_trials > 0 && !layout) {
    auto m = pm::monte_carlo(*reduced, omega, a.precision, a.mc_trials, a.seed);
    if (!m) return fail_compute(m.error());
    mc = *m;
    out["monte_carlo"] = {{"trials", m->trials},
                          {"failures", m->failures},
                          {"seed", a.seed},
                          {"alpha_deg", m->sigma.alpha_deg},
                          {"beta_deg", m->sigma.beta_deg},
                          {"gamma_deg", m->sigma.gamma_deg}};
  } else if (a.mc_trials > 0) {
    spdlog::warn("--monte-carlo applies to the three-prism method only; ignored with --layout");
  }

  if (a.json) {
    fmt::print("{}\n", out.dump(2));
    return kExitOk;
  }
  if (a.csv) {
    fmt::print(
        "method,oriented,alpha_deg,beta_deg,gamma_deg,sigma_alpha_deg,sigma_beta_deg,"
        "sigma_gamma_deg,sigma0,layout_ok\n");
    fmt::print("{},{},{:.9f},{:.9f},{:.9f},{:.6f},{:.6f},{:.6f},{},{}\n",
               out["method"].get<std::string>(), omega ? "true" : "false", att.alpha_deg,
               att.beta_deg, att.gamma_deg, sig.alpha_deg, sig.beta_deg, sig.gamma_deg,
               fit ? fmt::format("{:.4f}", fit->sigma0) : std::string(),
               fit ? (fit->layout_ok ? "true" : "false") : "");
    return kExitOk;
  }

  // Table for people.
  fmt::print("{}: {} ({} prisms, {} observations)\n", a.file,
             layout ? "least-squares rigid-body fit to the layout"
                    : "three-prism method (docs/geodesy.md eqs. 3-9)",
             reduced->size(), obs->size());
  fmt::print("precision: {}\" angles, {} mm + {} ppm distances (1-sigma)\n\n",
             a.precision.angle_arcsec, a.precision.dist_mm, a.precision.dist_ppm);
  fmt::print("  {:<14} {:>14} {:>10}  {}\n", "angle", "value [deg]", "1-sigma", "meaning");
  fmt::print("  {:<14} {:>14.6f} {:>10.4f}  {}\n", "alpha (yaw)", att.alpha_deg, sig.alpha_deg,
             omega ? fmt::format("azimuth of P1->P2 (omega = {} deg)", *omega)
                   : std::string("from the circle zero: UNORIENTED (give --omega)"));
  fmt::print("  {:<14} {:>14.6f} {:>10.4f}  {}\n", "beta (pitch)", att.beta_deg, sig.beta_deg,
             "+ when P2 (+N_PT end) is lower");
  fmt::print("  {:<14} {:>14.6f} {:>10.4f}  {}\n", "gamma (roll)", att.gamma_deg, sig.gamma_deg,
             "+ when the +E_PT end is higher");
  fmt::print("  (aerospace pitch = -beta, roll = -gamma; docs/conventions.md §3)\n");
  if (three) {
    fmt::print("\n  S12 {:.4f} m, S13 {:.4f} m, theta {:.4f} deg\n", three->s12_m, three->s13_m,
               three->theta_deg);
    fmt::print(
        "  note: the paper's eq. 9 control is an identity and checks nothing; --layout checks "
        "the prism distances\n");
  }
  if (mc) {
    fmt::print("  Monte Carlo ({} trials, seed {}): sigma {:.4f} / {:.4f} / {:.4f} deg\n",
               mc->trials, a.seed, mc->sigma.alpha_deg, mc->sigma.beta_deg, mc->sigma.gamma_deg);
  }
  if (fit) {
    fmt::print("\n  sigma0 {:.3f} (redundancy {}, {} iterations)\n", fit->sigma0, fit->redundancy,
               fit->iterations);
    fmt::print("\n  {:<8} {:>10} {:>10} {:>10} {:>8}\n", "prism", "dN [mm]", "dE [mm]", "dU [mm]",
               "|e|/sig");
    for (const auto& r : fit->residuals) {
      fmt::print("  {:<8} {:>10.2f} {:>10.2f} {:>10.2f} {:>8.2f}\n", r.prism,
                 plumb::units::m_to_mm(r.residual_m[0]), plumb::units::m_to_mm(r.residual_m[1]),
                 plumb::units::m_to_mm(r.residual_m[2]), r.normalised);
    }
    fmt::print("\n  {:<10} {:>12} {:>12} {:>10} {:>10}  {}\n", "distance", "measured [m]",
               "layout [m]", "diff [mm]", "sig [mm]", "check");
    for (const auto& c : fit->layout_check) {
      fmt::print("  {:<10} {:>12.4f} {:>12.4f} {:>10.2f} {:>10.2f}  {}\n", c.from + "-" + c.to,
                 c.measured_m, c.layout_m, plumb::units::m_to_mm(c.diff_m),
                 plumb::units::m_to_mm(c.sigma_m), c.ok ? "ok" : "FAIL");
    }
    fmt::print("  layout check: {}\n",
               fit->layout_ok ? "passed" : "FAILED (wrong layout or prism)");
  }
  return kExitOk;
}

// ---------------------------------------------------------------------------------------------
// geodesy plan

struct PlanArgs {
  std::vector<double> distances_m{5.0, 10.0, 20.0, 50.0, 100.0};
  std::vector<double> spacings_m{0.1, 0.2, 0.3, 0.5, 1.0};
  double target_deg = 0.0;
  bool have_target = false;
  bool json = false;
  double alpha_deg = pm::PlanOptions{}.alpha_deg;
  pm::InstrumentPrecision precision;
};

int run_plan(const PlanArgs& a) {
  pm::PlanOptions opt;
  opt.alpha_deg = a.alpha_deg;
  if (auto ok = pm::validate_precision(a.precision); !ok) {
    spdlog::error("{}", ok.error().message);
    return kExitUsage;
  }
  json grid = json::array();
  std::vector<std::vector<std::optional<pm::PlanPoint>>> table;
  for (double d : a.distances_m) {
    table.emplace_back();
    for (double s : a.spacings_m) {
      auto pt = pm::plan_point(d, s, a.precision, opt);
      if (!pt) {
        if (pt.error().code != pm::GeometryErrc::invalid_argument) return fail_compute(pt.error());
        table.back().push_back(std::nullopt);  // spacing > D/2: outside the planning geometry
        continue;
      }
      table.back().push_back(*pt);
      grid.push_back({{"distance_m", pt->distance_m},
                      {"spacing_m", pt->spacing_m},
                      {"sigma_alpha_deg", pt->sigma_alpha_deg},
                      {"sigma_beta_deg", pt->sigma_beta_deg},
                      {"sigma_gamma_deg", pt->sigma_gamma_deg},
                      {"approx_deg", pt->approx_deg}});
    }
  }
  json mins = json::array();
  std::vector<pm::MinSpacing> min_rows;
  if (a.have_target) {
    for (double d : a.distances_m) {
      auto ms = pm::min_spacing(d, a.target_deg, a.precision, opt);
      if (!ms) return fail_compute(ms.error());
      min_rows.push_back(*ms);
      mins.push_back({{"distance_m", ms->distance_m},
                      {"target_deg", ms->target_deg},
                      {"spacing_m", ms->spacing_m},
                      {"spacing_beta_m", ms->spacing_beta_m},
                      {"spacing_gamma_m", ms->spacing_gamma_m},
                      {"approx_m", ms->approx_m}});
    }
  }
  const std::string geometry = fmt::format(
      "right-angle layout, level platform, level sights; distance to the layout centroid; "
      "alpha {} deg relative to the line of sight; first-order propagation of the paper method",
      a.alpha_deg);
  if (a.json) {
    json out;
    out["geometry"] = geometry;
    out["precision"] = precision_json(a.precision);
    out["grid"] = grid;
    if (a.have_target) out["min_spacing"] = mins;
    fmt::print("{}\n", out.dump(2));
    return kExitOk;
  }
  fmt::print("pitch / roll 1-sigma [deg] ({}\" , {} mm + {} ppm)\n{}\n\n", a.precision.angle_arcsec,
             a.precision.dist_mm, a.precision.dist_ppm, geometry);
  fmt::print("  {:>8}", "D \\ S");
  for (double s : a.spacings_m) fmt::print(" {:>17}", fmt::format("{} m", s));
  fmt::print("\n");
  for (std::size_t i = 0; i < a.distances_m.size(); ++i) {
    fmt::print("  {:>8}", fmt::format("{} m", a.distances_m[i]));
    for (const auto& cell : table[i]) {
      fmt::print(" {:>17}",
                 cell ? fmt::format("{:.4f} / {:.4f}", cell->sigma_beta_deg, cell->sigma_gamma_deg)
                      : std::string("-"));
    }
    fmt::print("\n");
  }
  if (a.have_target) {
    fmt::print("\nminimum spacing for {} deg (pitch and roll):\n", a.target_deg);
    fmt::print("  {:>8} {:>10} {:>10} {:>10} {:>14}\n", "D [m]", "S [m]", "pitch [m]", "roll [m]",
               "sqrt2 D sz/t");
    for (const auto& m : min_rows) {
      fmt::print("  {:>8} {:>10.3f} {:>10.3f} {:>10.3f} {:>14.3f}\n", m.distance_m, m.spacing_m,
                 m.spacing_beta_m, m.spacing_gamma_m, m.approx_m);
    }
  }
  return kExitOk;
}

// ---------------------------------------------------------------------------------------------
// geodesy observations: every polar observation of a file, as recorded (model/field_session.hpp
// parse_observation_file; formats in docs/gsi.md and docs/calibration.md §7).

struct ObservationsArgs {
  std::string file;
  std::string format = "auto";
  bool json = false;
};

std::string iso_utc(std::int64_t ns) { return plumb::format_rfc3339_utc_ms(ns); }

int run_observations(const ObservationsArgs& a) {
  std::ifstream in(a.file, std::ios::binary);
  if (!in) {
    spdlog::error("{}: cannot open: {}", a.file, std::strerror(errno));
    return kExitInput;
  }
  std::stringstream text;
  text << in.rdbuf();
  if (in.bad()) {
    spdlog::error("{}: read error", a.file);
    return kExitInput;
  }
  const auto format = pm::observation_format_from_string(a.format);
  auto f = pm::parse_observation_file(text.str(), a.file, *format);
  if (!f) {
    spdlog::error("{}", f.error().message);
    return kExitInput;
  }
  for (const auto& w : f->warnings) {
    if (w.line > 0)
      fmt::print(stderr, "{}:{}: warning: {}\n", a.file, w.line, w.message);
    else
      fmt::print(stderr, "{}: warning: {}\n", a.file, w.message);
  }
  if (f->observations.empty()) {
    spdlog::error("{}: no polar observation in the file ({})", a.file, pm::to_string(f->format));
    return kExitInput;
  }
  if (a.json) {
    for (const auto& o : f->observations) {
      json j;
      j["line"] = o.line;
      j["point"] = o.point;
      j["hz_deg"] = o.hz_deg;
      j["v_deg"] = o.v_deg;
      j["s_m"] = o.s_m;
      j["face"] = o.face;
      if (o.utc_ns) j["time_utc"] = iso_utc(*o.utc_ns);
      j["setup"] = o.setup;
      fmt::print("{}\n", j.dump());
    }
    return kExitOk;
  }
  fmt::print("{}: {}, {} observations, {} setup(s); angles as recorded (face II not reduced)\n",
             a.file, pm::to_string(f->format), f->observations.size(), f->setups);
  fmt::print("  {:>6} {:<16} {:>14} {:>14} {:>12} {:>4} {:>5}  {}\n", "line", "point", "hz [deg]",
             "v [deg]", "s [m]", "face", "setup", "time (UTC)");
  for (const auto& o : f->observations)
    fmt::print("  {:>6} {:<16} {:>14.6f} {:>14.6f} {:>12.4f} {:>4} {:>5}  {}\n", o.line, o.point,
               o.hz_deg, o.v_deg, o.s_m, o.face, o.setup,
               o.utc_ns ? iso_utc(*o.utc_ns) : std::string("-"));
  return kExitOk;
}

void add_precision_options(CLI::App* cmd, pm::InstrumentPrecision* p) {
  cmd->add_option("--angle-sigma-arcsec", p->angle_arcsec,
                  "1-sigma of Hz and V in arcsec (default 2, Leica TC802)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--dist-sigma-mm", p->dist_mm,
                  "distance 1-sigma constant part a [mm] (default 2)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--dist-sigma-ppm", p->dist_ppm,
                  "distance 1-sigma proportional part b [ppm] (default 2)")
      ->check(CLI::NonNegativeNumber);
}

}  // namespace

plumb::Result<std::vector<plumb::model::LayoutPoint>> load_layout_file(const std::string& path) {
  return load_layout(path);
}

void register_geodesy(CLI::App& app, int* exit_code) {
  CLI::App* geo =
      app.add_subcommand("geodesy", "platform attitude from total-station data (offline)");
  geo->require_subcommand(1);

  auto aa = std::make_shared<AttitudeArgs>();
  CLI::App* att = geo->add_subcommand(
      "attitude", "alpha, beta, gamma of the prism platform with first-order 1-sigma\n"
                  "  e.g. plumbctl geodesy attitude obs.csv --omega 12.5 --json");
  att->add_option("FILE", aa->file, "observations CSV")->required();
  att->add_option("--omega", aa->omega_deg,
                  "circle orientation [deg]: azimuth of the circle zero; without it alpha is "
                  "unoriented (pitch and roll are unaffected)");
  att->add_option("--layout", aa->layout,
                  "platform layout CSV 'prism,n_m,e_m,u_m' (platform frame): use the weighted "
                  "least-squares fit, with residuals, sigma0 and a layout distance check");
  auto* json_flag = att->add_flag("--json", aa->json, "JSON output");
  auto* csv_flag = att->add_flag("--csv", aa->csv, "one CSV line output");
  json_flag->excludes(csv_flag);
  att->add_option("--format", aa->format,
                  "FILE format: csv, gsi (Leica GSI-8/16) or auto (default: .gsi is GSI)")
      ->check(CLI::IsMember({"auto", "csv", "gsi"}));
  att->add_option("--angle-unit", aa->angle_unit,
                  "unit of the hz/v columns: deg, gon or dms (DDD.MMSS)")
      ->check(CLI::IsMember({"deg", "gon", "dms"}));
  add_precision_options(att, &aa->precision);
  att->add_option("--monte-carlo", aa->mc_trials,
                  "also run a seeded Monte Carlo with N trials (three-prism method)")
      ->check(CLI::PositiveNumber);
  att->add_option("--seed", aa->seed, "Monte Carlo seed (std::mt19937_64)");
  att->footer(
      "FILE columns (header line, any order, extra columns ignored, '#' comments):\n"
      "  prism           P1, P2, P3 (any order; with --layout any ids of the layout)\n"
      "  hz_deg, v_deg   horizontal direction and ZENITH angle in degrees; or hz_gon/v_gon,\n"
      "                  hz_dms/v_dms (DDD.MMSS), the unit following the suffix; plain hz/v are\n"
      "                  in --angle-unit (default deg). V >= 180 deg (200 gon) is face II.\n"
      "  s_m             slope distance [m] (or s)\n"
      "  utc_ns|time_utc optional observation time (ns since epoch | ISO 8601 ...Z)\n"
      "Face II rows and repeated rows of a prism are reduced to face I and averaged.\n"
      "A .gsi FILE (or --format gsi) is Leica GSI-8/16: WI 11 point id = prism, 21 Hz, 22 V,\n"
      "31 slope distance, units read per word (model/include/plumb/model/gsi.hpp).\n"
      "Exit codes: 0 ok, 2 usage, 3 input file unreadable/malformed (FILE:LINE:COL),\n"
      "4 computation impossible (degenerate geometry: collinear, coincident, too small, ...).");
  att->callback([aa, att, exit_code] {
    aa->have_omega = att->count("--omega") > 0;
    *exit_code = run_attitude(*aa);
  });

  auto oa = std::make_shared<ObservationsArgs>();
  CLI::App* obs = geo->add_subcommand(
      "observations", "every polar observation of a GSI or CSV file (all setups), as recorded\n"
                      "  e.g. plumbctl geodesy observations JOB.GSI --json");
  obs->add_option("FILE", oa->file, "observation file (Leica GSI-8/16 or CSV)")->required();
  obs->add_option("--format", oa->format,
                  "auto (default: .gsi name or GSI-looking content is GSI), gsi or csv")
      ->check(CLI::IsMember({"auto", "csv", "gsi"}));
  obs->add_flag("--json", oa->json,
                "one JSON object per line: line, point, hz_deg, v_deg (zenith), s_m, face, "
                "time_utc (when recorded), setup");
  obs->footer(
      "Warnings (skipped blocks, carried DMS seconds, ...) go to stderr as FILE:LINE.\n"
      "Formats: docs/gsi.md (GSI) and docs/calibration.md section 7 (CSV).\n"
      "Exit codes: 0 at least one observation read, 3 none or the file unreadable/malformed.");
  obs->callback([oa, exit_code] { *exit_code = run_observations(*oa); });

  auto pa = std::make_shared<PlanArgs>();
  CLI::App* plan = geo->add_subcommand(
      "plan", "pitch/roll precision over spacings and distances; minimum spacing for a target\n"
              "  e.g. plumbctl geodesy plan --distance 20 --spacing 0.3 --target-deg 0.005");
  plan->add_option("--distance", pa->distances_m,
                   "instrument distances [m] (default 5 10 20 50 100)")
      ->check(CLI::PositiveNumber);
  plan->add_option("--spacing", pa->spacings_m,
                   "prism spacings S12 = S13 [m] (default 0.1 0.2 0.3 0.5 1)")
      ->check(CLI::PositiveNumber);
  plan->add_option("--target-deg", pa->target_deg,
                   "target 1-sigma for pitch and roll: print the minimum spacing per distance")
      ->check(CLI::PositiveNumber);
  plan->add_option("--alpha-deg", pa->alpha_deg,
                   "platform yaw relative to the line of sight (default -45: symmetric)");
  plan->add_flag("--json", pa->json, "JSON output");
  add_precision_options(plan, &pa->precision);
  plan->callback([pa, plan, exit_code] {
    pa->have_target = plan->count("--target-deg") > 0;
    *exit_code = run_plan(*pa);
  });
}

}  // namespace plumbctl
