// SPDX-License-Identifier: Apache-2.0
// Observation reduction (face II to face I, averaging) and polar <-> N-E-U (docs/geodesy.md eq. 3).
#include "plumb/model/geometry.hpp"

#include <algorithm>
#include <cmath>
#include <string_view>
#include <utility>

#include "plumb/enum_names.hpp"
#include "plumb/units.hpp"

namespace plumb::model {

constexpr EnumName<GeometryErrc> kGeometryErrcNames[] = {
    {GeometryErrc::invalid_argument, "invalid_argument"},
    {GeometryErrc::non_finite_value, "non_finite_value"},
    {GeometryErrc::non_positive_distance, "non_positive_distance"},
    {GeometryErrc::angle_out_of_range, "angle_out_of_range"},
    {GeometryErrc::invalid_precision, "invalid_precision"},
    {GeometryErrc::too_few_prisms, "too_few_prisms"},
    {GeometryErrc::missing_prism, "missing_prism"},
    {GeometryErrc::unknown_prism, "unknown_prism"},
    {GeometryErrc::duplicate_prism, "duplicate_prism"},
    {GeometryErrc::inconsistent_repeats, "inconsistent_repeats"},
    {GeometryErrc::coincident_prisms, "coincident_prisms"},
    {GeometryErrc::collinear_prisms, "collinear_prisms"},
    {GeometryErrc::spacing_too_small, "spacing_too_small"},
    {GeometryErrc::wrong_side, "wrong_side"},
    {GeometryErrc::no_convergence, "no_convergence"},
};

const char* to_string(GeometryErrc e) noexcept { return name_of(kGeometryErrcNames, e, "unknown"); }

double angle_to_deg(double value, AngleUnit unit) {
  switch (unit) {
    case AngleUnit::deg:
      return value;
    case AngleUnit::gon:
      return units::gon_to_deg(value);
    case AngleUnit::dms:
      return units::dms_to_deg(value);
  }
  return value;
}

namespace {

struct Group {
  std::string prism;
  std::vector<double> hz_deg, v_deg, s_m;
  std::vector<std::int64_t> utc_ns;
  int n_face1 = 0;
  int n_face2 = 0;
};

std::string describe(const Observation& o, std::size_t index) {
  return "observation " + std::to_string(index + 1) + " (prism '" + o.prism + "')";
}

}  // namespace

GeoResult<std::vector<ReducedObservation>> reduce_observations(
    std::span<const Observation> observations, const ReductionOptions& options) {
  std::vector<Group> groups;
  for (std::size_t i = 0; i < observations.size(); ++i) {
    const Observation& o = observations[i];
    if (o.prism.empty()) {
      return fail(GeometryErrc::invalid_argument, describe(o, i) + ": empty prism id");
    }
    if (!std::isfinite(o.hz_deg) || !std::isfinite(o.v_deg) || !std::isfinite(o.s_m)) {
      return fail(GeometryErrc::non_finite_value, describe(o, i) + ": non-finite Hz, V or s");
    }
    if (o.s_m <= 0.0) {
      return fail(GeometryErrc::non_positive_distance,
                  describe(o, i) + ": slope distance must be > 0 m");
    }
    if (o.hz_deg < 0.0 || o.hz_deg >= 360.0 || o.v_deg < 0.0 || o.v_deg >= 360.0) {
      return fail(GeometryErrc::angle_out_of_range,
                  describe(o, i) + ": Hz and V must be in [0, 360) deg");
    }
    // Face II (V in [180, 360) deg) to face I, conventions §2.
    const bool face2 = o.v_deg >= 180.0;
    const double hz1_deg = face2 ? units::wrap_360_deg(o.hz_deg + 180.0) : o.hz_deg;
    const double v1_deg = face2 ? 360.0 - o.v_deg : o.v_deg;

    auto it = std::find_if(groups.begin(), groups.end(),
                           [&](const Group& g) { return g.prism == o.prism; });
    if (it == groups.end()) {
      groups.push_back(Group{o.prism, {}, {}, {}, {}, 0, 0});
      it = groups.end() - 1;
    }
    it->hz_deg.push_back(hz1_deg);
    it->v_deg.push_back(v1_deg);
    it->s_m.push_back(o.s_m);
    if (o.utc_ns) it->utc_ns.push_back(*o.utc_ns);
    (face2 ? it->n_face2 : it->n_face1) += 1;
  }

  std::vector<ReducedObservation> out;
  out.reserve(groups.size());
  for (const Group& g : groups) {
    const auto n = static_cast<double>(g.hz_deg.size());
    // Circular mean of Hz: average the wrapped differences to the first value (exact for any
    // spread below 180 deg, and insensitive to the 0/360 seam).
    const double ref_deg = g.hz_deg.front();
    double sum_dhz = 0.0, min_dhz = 0.0, max_dhz = 0.0;
    for (double h : g.hz_deg) {
      const double d = units::wrap_180_deg(h - ref_deg);
      sum_dhz += d;
      min_dhz = std::min(min_dhz, d);
      max_dhz = std::max(max_dhz, d);
    }
    double sum_v = 0.0, sum_s = 0.0;
    for (double v : g.v_deg) sum_v += v;
    for (double s : g.s_m) sum_s += s;
    const auto [vmin, vmax] = std::minmax_element(g.v_deg.begin(), g.v_deg.end());
    const auto [smin, smax] = std::minmax_element(g.s_m.begin(), g.s_m.end());

    ReducedObservation r;
    r.prism = g.prism;
    r.hz_deg = units::wrap_360_deg(ref_deg + sum_dhz / n);
    r.v_deg = sum_v / n;
    r.s_m = sum_s / n;
    r.n_face1 = g.n_face1;
    r.n_face2 = g.n_face2;
    r.hz_spread_deg = max_dhz - min_dhz;
    r.v_spread_deg = *vmax - *vmin;
    r.s_spread_m = *smax - *smin;
    if (!g.utc_ns.empty()) {
      const std::int64_t t0 = g.utc_ns.front();
      double sum_dt = 0.0;
      for (std::int64_t t : g.utc_ns) sum_dt += static_cast<double>(t - t0);
      r.utc_ns = t0 + static_cast<std::int64_t>(
                          std::llround(sum_dt / static_cast<double>(g.utc_ns.size())));
    }
    if (r.hz_spread_deg > options.max_angle_spread_deg ||
        r.v_spread_deg > options.max_angle_spread_deg ||
        r.s_spread_m > options.max_distance_spread_m) {
      return fail(GeometryErrc::inconsistent_repeats,
                  "prism '" + g.prism + "': its " + std::to_string(g.hz_deg.size()) +
                      " observations disagree (spread Hz " +
                      std::to_string(units::deg_to_arcsec(r.hz_spread_deg)) + "\", V " +
                      std::to_string(units::deg_to_arcsec(r.v_spread_deg)) + "\", s " +
                      std::to_string(units::m_to_mm(r.s_spread_m)) + " mm)");
    }
    out.push_back(std::move(r));
  }
  return out;
}

Vec3 polar_to_neu(double hz_deg, double v_deg, double s_m, double omega_deg) {
  // docs/geodesy.md eq. 3: A = Hz + omega is the line-of-sight azimuth (erratum 3), z the zenith
  // angle.
  const double a_rad = units::deg_to_rad(hz_deg + omega_deg);
  const double z_rad = units::deg_to_rad(v_deg);
  const double h_m = s_m * std::sin(z_rad);
  return {h_m * std::cos(a_rad), h_m * std::sin(a_rad), s_m * std::cos(z_rad)};
}

Observation neu_to_polar(const Vec3& x_m, double omega_deg, Face face, std::string prism) {
  // Paper eq. 3, right-hand part, with atan2 and A = Hz + omega.
  const double h_m = std::hypot(x_m[0], x_m[1]);
  Observation o;
  o.prism = std::move(prism);
  o.s_m = std::sqrt(h_m * h_m + x_m[2] * x_m[2]);
  const double a_deg = units::rad_to_deg(std::atan2(x_m[1], x_m[0]));
  const double z_deg = units::rad_to_deg(std::atan2(h_m, x_m[2]));
  o.hz_deg = units::wrap_360_deg(a_deg - omega_deg);
  o.v_deg = z_deg;
  if (face == Face::two) {  // conventions §2, inverted
    o.hz_deg = units::wrap_360_deg(o.hz_deg + 180.0);
    o.v_deg = 360.0 - z_deg;
    if (o.v_deg >= 360.0) o.v_deg = 0.0;
  }
  return o;
}

}  // namespace plumb::model
