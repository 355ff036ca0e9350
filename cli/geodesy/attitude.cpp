// SPDX-License-Identifier: Apache-2.0
// plumbctl geodesy attitude: alpha, beta, gamma of the prism platform with their 1-sigma,
// by the three-prism method (first-order propagation, optional Monte Carlo) or, with a
// layout, the least-squares rigid-body fit (model/attitude.hpp, rigid_fit.hpp, precision.hpp).
// The outputs are attitude_output.cpp's.
#include <spdlog/spdlog.h>

#include <optional>
#include <utility>
#include <vector>

#include "commands.hpp"
#include "geodesy/geodesy.hpp"

namespace plumbctl::geodesy {
namespace {

// The attitude of `s.reduced`, filling s; the exit code of a failure, or nullopt.
std::optional<int> solve(const AttitudeArgs& a,
                         const std::optional<std::vector<pm::LayoutPoint>>& layout,
                         AttitudeSolution& s) {
  if (layout) {
    auto f = pm::fit_rigid(s.reduced, *layout, s.omega_deg, a.precision);
    if (!f) return fail_compute(f.error());
    s.fit = std::move(*f);
    s.attitude = s.fit->attitude;
    s.sigma = s.fit->sigma;
    if (a.mc_trials > 0) {
      spdlog::warn("--monte-carlo applies to the three-prism method only; ignored with --layout");
    }
    return std::nullopt;
  }
  auto three = pm::solve_attitude(s.reduced, s.omega_deg, a.precision);
  if (!three) return fail_compute(three.error());
  s.three = *three;
  s.attitude = three->attitude;
  auto p = pm::propagate_first_order(s.reduced, s.omega_deg, a.precision);
  if (!p) return fail_compute(p.error());
  s.sigma = *p;
  if (a.mc_trials > 0) {
    auto m = pm::monte_carlo(s.reduced, s.omega_deg, a.precision, a.mc_trials, a.seed);
    if (!m) return fail_compute(m.error());
    s.monte_carlo = *m;
  }
  return std::nullopt;
}

}  // namespace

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

  AttitudeSolution s;
  s.n_observations = obs->size();
  s.reduced = std::move(*reduced);
  s.omega_deg = a.have_omega ? std::optional<double>(a.omega_deg) : std::nullopt;
  s.least_squares = layout.has_value();
  if (auto failed = solve(a, layout, s)) return *failed;

  if (a.json) {
    print_attitude_json(a, s);
  } else if (a.csv) {
    print_attitude_csv(s);
  } else {
    print_attitude_table(a, s);
  }
  return kExitOk;
}

}  // namespace plumbctl::geodesy
