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
#include <CLI/CLI.hpp>
#include <memory>
#include <string>
#include <vector>

#include "commands.hpp"
#include "geodesy/geodesy.hpp"

namespace plumbctl {
namespace {

namespace pm = plumb::model;
using geodesy::AttitudeArgs;
using geodesy::ObservationsArgs;
using geodesy::PlanArgs;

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
  return geodesy::load_layout(path);
}

void register_geodesy(CLI::App& app, int* exit_code) {
  CLI::App* geo =
      app.add_subcommand("geodesy", "platform attitude from total-station data (offline)");
  geo->require_subcommand(1);

  auto aa = std::make_shared<AttitudeArgs>();
  CLI::App* att =
      geo->add_subcommand("attitude",
                          "alpha, beta, gamma of the prism platform with first-order 1-sigma\n"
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
    *exit_code = geodesy::run_attitude(*aa);
  });

  auto oa = std::make_shared<ObservationsArgs>();
  CLI::App* obs =
      geo->add_subcommand("observations",
                          "every polar observation of a GSI or CSV file (all setups), as recorded\n"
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
  obs->callback([oa, exit_code] { *exit_code = geodesy::run_observations(*oa); });

  auto pa = std::make_shared<PlanArgs>();
  CLI::App* plan = geo->add_subcommand(
      "plan",
      "pitch/roll precision over spacings and distances; minimum spacing for a target\n"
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
    *exit_code = geodesy::run_plan(*pa);
  });
}

}  // namespace plumbctl
