// SPDX-License-Identifier: Apache-2.0
// Tower top displacement by trapezoidal integration of slopes (tower.hpp, docs/geodesy.md
// "Applying a calibration", docs/conventions.md §5).
#include "plumb/model/tower.hpp"

#include <cmath>
#include <string>

#include "plumb/units.hpp"

namespace plumb::model {
namespace {

Displacement with_ne(double dx, double dy, double cos_at, double sin_at) {
  // d_NE = R2(A_T) d_T (conventions.md §5).
  return {dx, dy, cos_at * dx - sin_at * dy, sin_at * dx + cos_at * dy};
}

}  // namespace

const char* to_string(BaseSegment b) noexcept {
  return b == BaseSegment::rotating ? "rotating" : "fixed";
}

Result<TowerProfile> tower_profile(std::span<const LevelSlope> levels, double tower_height_m,
                                   double tower_x_azimuth_deg, BaseSegment base) {
  if (levels.empty()) return fail(Errc::invalid_argument, "tower profile: no levels");
  if (!std::isfinite(tower_height_m) || !std::isfinite(tower_x_azimuth_deg))
    return fail(Errc::invalid_argument, "tower profile: height and azimuth must be finite");
  for (std::size_t k = 0; k < levels.size(); ++k) {
    const LevelSlope& l = levels[k];
    if (!std::isfinite(l.height_m) || !std::isfinite(l.slope_xt) || !std::isfinite(l.slope_yt))
      return fail(Errc::invalid_argument,
                  "tower profile: level " + std::to_string(k + 1) + " is not finite");
    if (k == 0 && l.height_m < 0)
      return fail(Errc::invalid_argument, "tower profile: the lowest level is below the base");
    if (k > 0 && !(l.height_m > levels[k - 1].height_m))
      return fail(Errc::invalid_argument, "tower profile: heights must increase strictly (level " +
                                              std::to_string(k + 1) + ")");
  }
  if (tower_height_m < levels.back().height_m)
    return fail(Errc::invalid_argument, "tower profile: the top is below the highest level");

  const double a = units::deg_to_rad(tower_x_azimuth_deg);
  const double ca = std::cos(a), sa = std::sin(a);
  TowerProfile p;
  // Base segment (conventions.md §5): fixed, d_1 = h_1 (0 + t_1) / 2; rotating, d_1 = h_1 t_1.
  const double w = base == BaseSegment::fixed ? 0.5 : 1.0;
  double dx = w * levels[0].height_m * levels[0].slope_xt;
  double dy = w * levels[0].height_m * levels[0].slope_yt;
  p.at_levels.push_back(with_ne(dx, dy, ca, sa));
  for (std::size_t k = 1; k < levels.size(); ++k) {
    const double dh = levels[k].height_m - levels[k - 1].height_m;
    dx += dh * 0.5 * (levels[k - 1].slope_xt + levels[k].slope_xt);
    dy += dh * 0.5 * (levels[k - 1].slope_yt + levels[k].slope_yt);
    p.at_levels.push_back(with_ne(dx, dy, ca, sa));
  }
  const double rest = tower_height_m - levels.back().height_m;  // d_top = d_n + (H-h_n) t_n
  p.top = with_ne(dx + rest * levels.back().slope_xt, dy + rest * levels.back().slope_yt, ca, sa);
  return p;
}

Result<Displacement> displacement_change(std::span<const LevelSlope> now,
                                         std::span<const LevelSlope> reference,
                                         double tower_height_m, double tower_x_azimuth_deg,
                                         BaseSegment base) {
  if (now.size() != reference.size())
    return fail(Errc::invalid_argument, "displacement change: the epochs have " +
                                            std::to_string(now.size()) + " and " +
                                            std::to_string(reference.size()) + " levels");
  for (std::size_t k = 0; k < now.size(); ++k)
    if (now[k].height_m != reference[k].height_m)
      return fail(Errc::invalid_argument, "displacement change: level " + std::to_string(k + 1) +
                                              " has a different height in the two epochs");
  auto a = tower_profile(now, tower_height_m, tower_x_azimuth_deg, base);
  if (!a) return unexpected(a.error());
  auto b = tower_profile(reference, tower_height_m, tower_x_azimuth_deg, base);
  if (!b) return unexpected(b.error());
  return Displacement{a->top.dx_t_m - b->top.dx_t_m, a->top.dy_t_m - b->top.dy_t_m,
                      a->top.dn_m - b->top.dn_m, a->top.de_m - b->top.de_m};
}

Result<LevelSlope> slope_from_tilt(const LevelAxisTilt& l) {
  if (!std::isfinite(l.height_m) || !std::isfinite(l.xt_deg) || !std::isfinite(l.yt_deg))
    return fail(Errc::invalid_argument, "level tilt is not finite");
  const double ux = std::sin(units::deg_to_rad(l.xt_deg));
  const double uy = std::sin(units::deg_to_rad(l.yt_deg));
  const double h2 = ux * ux + uy * uy;
  if (!(h2 < 1.0)) return fail(Errc::invalid_argument, "level tilt has no up vector");
  const double uz = std::sqrt(1.0 - h2);
  return LevelSlope{l.height_m, -ux / uz, -uy / uz};  // conventions.md §5
}

Result<TowerChange> tower_change(std::span<const LevelAxisTilt> now,
                                 std::span<const LevelAxisTilt> reference, double tower_height_m,
                                 double tower_x_azimuth_deg, BaseSegment base) {
  if (now.size() != reference.size())
    return fail(Errc::invalid_argument, "tower change: the epochs have " +
                                            std::to_string(now.size()) + " and " +
                                            std::to_string(reference.size()) + " levels");
  TowerChange c;
  std::vector<LevelSlope> a, b;
  for (std::size_t k = 0; k < now.size(); ++k) {
    auto sa = slope_from_tilt(now[k]);
    auto sb = slope_from_tilt(reference[k]);
    if (!sa || !sb)
      return fail(Errc::invalid_argument, "tower change: level " + std::to_string(k + 1) + ": " +
                                              (sa ? sb.error().message : sa.error().message));
    a.push_back(*sa);
    b.push_back(*sb);
    c.levels.push_back({now[k].height_m, now[k].xt_deg - reference[k].xt_deg,
                        now[k].yt_deg - reference[k].yt_deg});
  }
  auto d = displacement_change(a, b, tower_height_m, tower_x_azimuth_deg, base);
  if (!d) return unexpected(d.error());
  c.top = *d;
  // The same profiles level by level (displacement_change checked them).
  auto pa = tower_profile(a, tower_height_m, tower_x_azimuth_deg, base);
  auto pb = tower_profile(b, tower_height_m, tower_x_azimuth_deg, base);
  if (!pa || !pb) return unexpected(pa ? pb.error() : pa.error());
  for (std::size_t k = 0; k < a.size(); ++k) {
    const Displacement& x = pa->at_levels[k];
    const Displacement& y = pb->at_levels[k];
    c.at_levels.push_back(
        {x.dx_t_m - y.dx_t_m, x.dy_t_m - y.dy_t_m, x.dn_m - y.dn_m, x.de_m - y.de_m});
  }
  return c;
}

}  // namespace plumb::model
