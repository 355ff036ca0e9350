// SPDX-License-Identifier: Apache-2.0
// plumbctl geodesy plan: pitch/roll precision over prism spacings and instrument distances,
// and the minimum spacing for a target (model/plan.hpp), as a table or JSON.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <optional>
#include <string>
#include <vector>

#include "commands.hpp"
#include "geodesy/geodesy.hpp"

namespace plumbctl::geodesy {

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

}  // namespace plumbctl::geodesy
