// SPDX-License-Identifier: Apache-2.0
// Tower top displacement from slope vectors measured at several heights (trapezoid rule).
//
// docs/geodesy.md "Applying a calibration" and docs/conventions.md §5: levels at heights
// h_1 < ... < h_n (m above the tower base, where the displacement is zero) with slope
// vectors t_k = -(u_T,x, u_T,y) / u_T,z (ApplyPlan::apply's slope_xt / slope_yt). The base
// segment (0 to h_1) is a configured choice (conventions.md §5, "Base segment"):
//     fixed base (default):  slope 0 at height 0,  d_1 = h_1 (0 + t_1) / 2
//     rotating foundation:   L1's slope down to 0, d_1 = h_1 t_1
// then
//     d_k = d_{k-1} + (h_k - h_{k-1}) (t_{k-1} + t_k) / 2
//     d_top = d_n + (H - h_n) t_n
// reported in the tower frame (dx_t, dy_t) and as north/east d_NE = R2(A_T) d_T, plus the
// change since a reference epoch. 0.01 deg over 50 m is 8.7 mm.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "plumb/result.hpp"

namespace plumb::model {

// How the tower's axis runs from the base (height 0) to the lowest level (conventions.md §5).
enum class BaseSegment : std::uint8_t {
  fixed,     // the base cannot rotate: zero slope at height 0, linear up to L1's slope
  rotating,  // the foundation rotates with the tower: L1's slope held down to the base
};
const char* to_string(BaseSegment b) noexcept;  // "fixed", "rotating"

struct LevelSlope {
  double height_m = 0.0;  // above the tower base
  double slope_xt = 0.0;  // t_T,x (m per m of height)
  double slope_yt = 0.0;  // t_T,y
};

struct Displacement {
  double dx_t_m = 0.0;
  double dy_t_m = 0.0;
  double dn_m = 0.0;
  double de_m = 0.0;
};

struct TowerProfile {
  std::vector<Displacement> at_levels;  // d_k at each level's height
  Displacement top;                     // at height H
};

// Errors (invalid_argument): no level, non-finite values, heights not strictly increasing,
// h_1 < 0 or H < h_n.
Result<TowerProfile> tower_profile(std::span<const LevelSlope> levels, double tower_height_m,
                                   double tower_x_azimuth_deg, BaseSegment base);

// Change of the top displacement since a reference epoch (now - reference). Both epochs
// must have levels at the same heights, so that a missing sensor cannot masquerade as
// movement.
Result<Displacement> displacement_change(std::span<const LevelSlope> now,
                                         std::span<const LevelSlope> reference,
                                         double tower_height_m, double tower_x_azimuth_deg,
                                         BaseSegment base);

// ---- change since a reference epoch (conventions.md §5, "Change since a reference epoch")

// A level's corrected axis tilts at one epoch (the stored tower values' xt_deg / yt_deg).
struct LevelAxisTilt {
  double height_m = 0.0;
  double xt_deg = 0.0;  // X_T, + end up (conventions.md §5)
  double yt_deg = 0.0;
};

// The slope per unit height of a level from its axis tilts: u_T = (sin X_T, sin Y_T,
// sqrt(1 - sin^2 X_T - sin^2 Y_T)), t_T = -(u_T,x, u_T,y) / u_T,z (conventions.md §5).
// invalid_argument when not finite or sin^2 X_T + sin^2 Y_T >= 1.
Result<LevelSlope> slope_from_tilt(const LevelAxisTilt& level);

struct LevelTiltChange {
  double height_m = 0.0;
  double dxt_deg = 0.0;  // X_T(now) - X_T(reference)
  double dyt_deg = 0.0;
};

struct TowerChange {
  std::vector<LevelTiltChange> levels;  // bottom up, as given
  std::vector<Displacement> at_levels;  // d_k(now) - d_k(reference) at each level's height
  Displacement top;                     // d_top(now) - d_top(reference), same integration
};

// Change of every level's tilt and of the top displacement since a reference epoch. Both
// epochs are integrated with the same heights, tower and base (so a changed configuration
// cannot masquerade as movement): the levels must have the same heights in both.
Result<TowerChange> tower_change(std::span<const LevelAxisTilt> now,
                                 std::span<const LevelAxisTilt> reference, double tower_height_m,
                                 double tower_x_azimuth_deg, BaseSegment base);

}  // namespace plumb::model
