// SPDX-License-Identifier: Apache-2.0
// plumbctl geodesy, inside: the input files, the attitude computation and its three outputs,
// the survey planner and the observation listing, each in its own file of cli/geodesy/.
// geodesy_cmd.cpp registers the subcommands and calls run_*. Private to plumbctl.
#pragma once

#include <cstddef>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "plumb/model/attitude.hpp"
#include "plumb/model/geometry.hpp"
#include "plumb/model/observation.hpp"
#include "plumb/model/plan.hpp"
#include "plumb/model/precision.hpp"
#include "plumb/model/rigid_fit.hpp"
#include "plumb/result.hpp"

namespace plumbctl::geodesy {

namespace pm = plumb::model;
using json = nlohmann::ordered_json;

// ---- input_files.cpp: observations (CSV or Leica GSI) and prism layouts ----

// "deg", "gon" or "dms" -> the unit, else nullopt.
std::optional<pm::AngleUnit> parse_unit(const std::string& s);
// Observations of FILE: format "gsi", or "auto" with a .gsi/.GSI name, is Leica GSI-8/16;
// else CSV, its hz/v columns in `unit` when given (docs/plumbctl.md).
plumb::Result<std::vector<pm::Observation>> load_observations(const std::string& path,
                                                              std::optional<pm::AngleUnit> unit,
                                                              const std::string& format);
// Layout: CSV `prism,n_m,e_m,u_m` in the platform frame (conventions §3).
plumb::Result<std::vector<pm::LayoutPoint>> load_layout(const std::string& path);

// Log the error and return the exit code of an input (kExitInput) or computation
// (kExitCompute) failure.
int fail_input(const plumb::Error& e);
int fail_compute(const pm::GeometryError& e);

json precision_json(const pm::InstrumentPrecision& p);

// ---- attitude.cpp: geodesy attitude ----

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

// Everything one attitude run found, for the outputs (attitude_output.cpp).
struct AttitudeSolution {
  std::size_t n_observations = 0;               // rows of FILE
  std::vector<pm::ReducedObservation> reduced;  // one per prism, face I
  std::optional<double> omega_deg;              // --omega: alpha is oriented to north
  bool least_squares = false;                   // --layout: rigid-body fit, else three-prism method
  pm::Attitude attitude;
  pm::AttitudeSigma sigma;
  std::optional<pm::ThreePrismSolution> three;  // three-prism method
  std::optional<pm::RigidFit> fit;              // least-squares fit
  std::optional<pm::MonteCarloResult> monte_carlo;
};

// Loads FILE (and --layout), computes the attitude and its 1-sigma; prints the chosen output.
int run_attitude(const AttitudeArgs& a);

// ---- attitude_output.cpp: the three outputs of geodesy attitude ----

void print_attitude_json(const AttitudeArgs& a, const AttitudeSolution& s);
void print_attitude_csv(const AttitudeSolution& s);
void print_attitude_table(const AttitudeArgs& a, const AttitudeSolution& s);

// ---- plan.cpp: geodesy plan ----

struct PlanArgs {
  std::vector<double> distances_m{5.0, 10.0, 20.0, 50.0, 100.0};
  std::vector<double> spacings_m{0.1, 0.2, 0.3, 0.5, 1.0};
  double target_deg = 0.0;
  bool have_target = false;
  bool json = false;
  double alpha_deg = pm::PlanOptions{}.alpha_deg;
  pm::InstrumentPrecision precision;
};

int run_plan(const PlanArgs& a);

// ---- observations.cpp: geodesy observations ----

struct ObservationsArgs {
  std::string file;
  std::string format = "auto";
  bool json = false;
};

int run_observations(const ObservationsArgs& a);

}  // namespace plumbctl::geodesy
