// SPDX-License-Identifier: Apache-2.0
// Survey planner: pitch/roll precision over prism spacings and instrument distances (the
// corrected paper Fig. 5) and the minimum spacing for a target precision.
//
// Planning geometry (documented choice): right-angle layout P1 = (0,0,0), P2 = (S,0,0),
// P3 = (0,S,0) in PT; platform level; instrument at the prisms' height (level sights); D is the
// horizontal distance from the instrument to the layout's centroid, which lies on the circle
// zero; the platform is yawed by alpha_deg (default -45 deg: the bisector of the right angle
// along the line of sight, P1 nearest at D - 0.47 S, P2 and P3 at about D + 0.24 S, 0.71 S
// either side). For this symmetric layout docs/geodesy.md's closed form sqrt(2) D sigma_z / S holds
// within ~1 % for S <= 0.1 D. sigma comes from first-order propagation of the paper method
// (precision.hpp), not from the closed form, which is reported beside it.
#pragma once

#include <span>
#include <vector>

#include "plumb/model/geometry.hpp"
#include "plumb/model/observation.hpp"

namespace plumb::model {

struct PlanOptions {
  double alpha_deg = -45.0;  // platform yaw: azimuth of P1->P2; the sight to the centroid is N
};

struct PlanPoint {
  double distance_m = 0.0;
  double spacing_m = 0.0;
  double sigma_alpha_deg = 0.0;
  double sigma_beta_deg = 0.0;
  double sigma_gamma_deg = 0.0;
  double approx_deg = 0.0;  // sqrt(2) D sigma_z / S
};

struct MinSpacing {
  double distance_m = 0.0;
  double target_deg = 0.0;
  double spacing_m = 0.0;        // both pitch and roll <= target
  double spacing_beta_m = 0.0;   // pitch alone
  double spacing_gamma_m = 0.0;  // roll alone
  double approx_m = 0.0;         // sqrt(2) D sigma_z / target
};

// The noise-free face-I observations of the planning geometry.
std::vector<Observation> plan_observations(double distance_m, double spacing_m,
                                           const PlanOptions& options = {});

GeoResult<PlanPoint> plan_point(double distance_m, double spacing_m,
                                const InstrumentPrecision& precision = {},
                                const PlanOptions& options = {});

// Every (distance, spacing) pair, distances outermost.
GeoResult<std::vector<PlanPoint>> plan_grid(std::span<const double> distances_m,
                                            std::span<const double> spacings_m,
                                            const InstrumentPrecision& precision = {},
                                            const PlanOptions& options = {});

// The smallest spacing with sigma <= target_deg, by bisection on the first-order sigma
// (to 1e-9 relative). Error spacing_too_small when even S = D cannot reach the target.
GeoResult<MinSpacing> min_spacing(double distance_m, double target_deg,
                                  const InstrumentPrecision& precision = {},
                                  const PlanOptions& options = {});

}  // namespace plumb::model
