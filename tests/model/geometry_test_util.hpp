// SPDX-License-Identifier: Apache-2.0
// Shared fixtures for the geometry tests: test vector TV1 (docs/geodesy.md) and random scenarios.
#pragma once

#include <cmath>
#include <random>
#include <vector>

#include "plumb/model/attitude.hpp"
#include "plumb/model/geometry.hpp"
#include "plumb/model/observation.hpp"
#include "plumb/units.hpp"

namespace plumb::model::testing {

// docs/geodesy.md "Test vector TV1": rounded published inputs (omega = 0).
inline std::vector<Observation> tv1_observations() {
  return {
      {"P1", 9.84113176, 92.01533623, 9.952512246, std::nullopt},
      {"P2", 10.23072649, 91.9543393, 10.14019569, std::nullopt},
      {"P3", 10.92995574, 92.01892062, 9.885319695, std::nullopt},
  };
}
inline constexpr double kTv1AlphaDeg = 30.0;
inline constexpr double kTv1BetaDeg = -1.2;
inline constexpr double kTv1GammaDeg = 0.5;

inline std::vector<ReducedObservation> reduced(const std::vector<Observation>& obs) {
  auto r = reduce_observations(obs);
  if (!r) std::abort();
  return *r;
}

// A random platform seen from a random instrument position (brief: |beta|, |gamma| <= 5 deg,
// distances 3-150 m, random omega).
struct Scenario {
  Attitude truth;
  Vec3 x_origin_m{};
  double omega_deg = 0.0;
  std::vector<LayoutPoint> layout;
};

inline Scenario random_scenario(std::mt19937_64& rng, int extra_prisms = 0) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  auto uni = [&](double a, double b) { return a + (b - a) * u(rng); };
  Scenario s;
  s.truth.alpha_deg = uni(-180.0, 180.0);
  s.truth.beta_deg = uni(-5.0, 5.0);
  s.truth.gamma_deg = uni(-5.0, 5.0);
  s.truth.oriented = true;
  s.omega_deg = uni(0.0, 360.0);
  const double d_m = uni(3.0, 150.0);
  const double az_rad = units::deg_to_rad(uni(0.0, 360.0));
  const double dh_m = uni(-0.2, 0.2) * d_m;  // sights up to ~11 deg from level
  s.x_origin_m = {d_m * std::cos(az_rad), d_m * std::sin(az_rad), dh_m};
  const double s12_m = uni(0.5, 2.0), s13_m = uni(0.5, 2.0);
  const double theta_rad = units::deg_to_rad(uni(45.0, 135.0));
  s.layout = {{"P1", {0.0, 0.0, 0.0}},
              {"P2", {s12_m, 0.0, 0.0}},
              {"P3", {s13_m * std::cos(theta_rad), s13_m * std::sin(theta_rad), 0.0}}};
  for (int k = 0; k < extra_prisms; ++k) {
    s.layout.push_back(
        {"P" + std::to_string(4 + k), {uni(-1.0, 2.0), uni(0.3, 2.0), uni(-0.3, 0.3)}});
  }
  return s;
}

// Observations of a scenario: 0 face I only, 1 face II only, 2 both faces.
inline std::vector<Observation> observe(const Scenario& s, int faces) {
  std::vector<Observation> out;
  if (faces != 1) {
    auto f1 = simulate_observations(s.truth, s.x_origin_m, s.layout, s.omega_deg, Face::one);
    out.insert(out.end(), f1.begin(), f1.end());
  }
  if (faces != 0) {
    auto f2 = simulate_observations(s.truth, s.x_origin_m, s.layout, s.omega_deg, Face::two);
    out.insert(out.end(), f2.begin(), f2.end());
  }
  return out;
}

}  // namespace plumb::model::testing
