// SPDX-License-Identifier: Apache-2.0
// Attitude precision: point covariances, first-order (Jacobian) propagation, seeded Monte
// Carlo and the closed forms of docs/geodesy.md "Precision (first order, level sights)".
#include "plumb/model/precision.hpp"

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "geometry_math.hpp"
#include "plumb/units.hpp"

namespace plumb::model {

ObservationSigma observation_sigma(const ReducedObservation& obs, const InstrumentPrecision& p) {
  // An average of n independent readings has sigma / sqrt(n).
  const double root_n = std::sqrt(static_cast<double>(std::max(1, obs.count())));
  ObservationSigma s;
  s.hz_rad = units::arcsec_to_rad(p.angle_arcsec) / root_n;
  s.v_rad = units::arcsec_to_rad(p.angle_arcsec) / root_n;
  s.s_m = (units::mm_to_m(p.dist_mm) + p.dist_ppm * 1e-6 * obs.s_m) / root_n;  // a + b s
  return s;
}

GeoResult<bool> validate_precision(const InstrumentPrecision& p) {
  if (!std::isfinite(p.angle_arcsec) || !std::isfinite(p.dist_mm) || !std::isfinite(p.dist_ppm) ||
      p.angle_arcsec < 0.0 || p.dist_mm < 0.0 || p.dist_ppm < 0.0) {
    return fail(GeometryErrc::invalid_precision,
                "instrument precision must be finite and >= 0 (angle arcsec, a mm, b ppm)");
  }
  if (p.angle_arcsec == 0.0 && p.dist_mm == 0.0 && p.dist_ppm == 0.0) {
    return fail(GeometryErrc::invalid_precision, "instrument precision is all zero");
  }
  return true;
}

Mat3 point_covariance_m2(const ReducedObservation& obs, const InstrumentPrecision& p,
                         double omega_deg) {
  // Jacobian of eq. 3, x = s (sin z cos A, sin z sin A, cos z), columns d/dA, d/dz, d/ds.
  const ObservationSigma sig = observation_sigma(obs, p);
  const double a = units::deg_to_rad(obs.hz_deg + omega_deg);
  const double z = units::deg_to_rad(obs.v_deg);
  const double s = obs.s_m;
  const Vec3 ja{-s * std::sin(z) * std::sin(a), s * std::sin(z) * std::cos(a), 0.0};
  const Vec3 jz{s * std::cos(z) * std::cos(a), s * std::cos(z) * std::sin(a), -s * std::sin(z)};
  const Vec3 js{std::sin(z) * std::cos(a), std::sin(z) * std::sin(a), std::cos(z)};
  Mat3 c{};
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      c[i][j] = ja[i] * ja[j] * sig.hz_rad * sig.hz_rad + jz[i] * jz[j] * sig.v_rad * sig.v_rad +
                js[i] * js[j] * sig.s_m * sig.s_m;
    }
  }
  return c;
}

namespace {

AttitudeSigma sigma_from_covariance(const Mat3& cov_deg2) {
  AttitudeSigma out;
  out.covariance_deg2 = cov_deg2;
  out.alpha_deg = std::sqrt(cov_deg2[0][0]);
  out.beta_deg = std::sqrt(cov_deg2[1][1]);
  out.gamma_deg = std::sqrt(cov_deg2[2][2]);
  return out;
}

Vec3 angles(const Attitude& a) { return {a.alpha_deg, a.beta_deg, a.gamma_deg}; }

}  // namespace

GeoResult<AttitudeSigma> propagate_first_order(std::span<const ReducedObservation> observations,
                                               std::optional<double> omega_deg,
                                               const InstrumentPrecision& precision,
                                               const SolveOptions& options) {
  if (auto ok = validate_precision(precision); !ok) return unexpected(std::move(ok).error());
  auto nominal = solve_attitude(observations, omega_deg, precision, options);
  if (!nominal) return unexpected(std::move(nominal).error());

  // Central differences over every (Hz, V, s). Steps: 1e-4 deg and 1e-4 m — truncation error
  // ~ (step/scale)^2 ~ 1e-8 relative, rounding ~ 1e-15 m / 1e-4 m; both negligible.
  constexpr double kAngleStepDeg = 1e-4;
  constexpr double kDistStepM = 1e-4;
  std::vector<ReducedObservation> work(observations.begin(), observations.end());
  Mat3 cov{};
  for (std::size_t k = 0; k < work.size(); ++k) {
    const ObservationSigma sig = observation_sigma(work[k], precision);
    double* const fields[3] = {&work[k].hz_deg, &work[k].v_deg, &work[k].s_m};
    const double steps[3] = {kAngleStepDeg, kAngleStepDeg, kDistStepM};
    const double sigmas[3] = {units::rad_to_deg(sig.hz_rad), units::rad_to_deg(sig.v_rad),
                              sig.s_m};  // in the unit of the field (deg, deg, m)
    for (int f = 0; f < 3; ++f) {
      const double saved = *fields[f];
      *fields[f] = saved + steps[f];
      auto plus = solve_attitude(work, omega_deg, precision, options);
      *fields[f] = saved - steps[f];
      auto minus = solve_attitude(work, omega_deg, precision, options);
      *fields[f] = saved;
      if (!plus) return unexpected(std::move(plus).error());
      if (!minus) return unexpected(std::move(minus).error());
      const Vec3 ap = angles(plus->attitude), am = angles(minus->attitude);
      const Vec3 jcol{units::wrap_180_deg(ap[0] - am[0]) / (2.0 * steps[f]),
                      (ap[1] - am[1]) / (2.0 * steps[f]), (ap[2] - am[2]) / (2.0 * steps[f])};
      for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) cov[i][j] += jcol[i] * jcol[j] * sigmas[f] * sigmas[f];
      }
    }
  }
  return sigma_from_covariance(cov);
}

GeoResult<MonteCarloResult> monte_carlo(std::span<const ReducedObservation> observations,
                                        std::optional<double> omega_deg,
                                        const InstrumentPrecision& precision, std::size_t trials,
                                        std::uint64_t seed, const SolveOptions& options) {
  if (trials < 2) return fail(GeometryErrc::invalid_argument, "Monte Carlo needs >= 2 trials");
  if (auto ok = validate_precision(precision); !ok) return unexpected(std::move(ok).error());
  auto nominal = solve_attitude(observations, omega_deg, precision, options);
  if (!nominal) return unexpected(std::move(nominal).error());
  const Vec3 a0 = angles(nominal->attitude);

  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<ReducedObservation> work(observations.begin(), observations.end());
  std::vector<ObservationSigma> sig;
  for (const auto& o : observations) sig.push_back(observation_sigma(o, precision));

  std::vector<Vec3> dev;
  dev.reserve(trials);
  std::size_t failures = 0;
  for (std::size_t t = 0; t < trials; ++t) {
    for (std::size_t k = 0; k < work.size(); ++k) {
      work[k].hz_deg = observations[k].hz_deg + units::rad_to_deg(sig[k].hz_rad) * normal(rng);
      work[k].v_deg = observations[k].v_deg + units::rad_to_deg(sig[k].v_rad) * normal(rng);
      work[k].s_m = observations[k].s_m + sig[k].s_m * normal(rng);
    }
    auto r = solve_attitude(work, omega_deg, precision, options);
    if (!r) {
      ++failures;
      continue;
    }
    const Vec3 a = angles(r->attitude);
    dev.push_back({units::wrap_180_deg(a[0] - a0[0]), a[1] - a0[1], a[2] - a0[2]});
  }
  if (dev.size() < 2) {
    return fail(GeometryErrc::spacing_too_small,
                "Monte Carlo: fewer than two trials gave a solution");
  }
  const auto n = static_cast<double>(dev.size());
  Vec3 mean{};
  for (const Vec3& d : dev) mean = detail::add(mean, d);
  mean = detail::scale(mean, 1.0 / n);
  Mat3 cov{};
  for (const Vec3& d : dev) {
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) cov[i][j] += (d[i] - mean[i]) * (d[j] - mean[j]);
    }
  }
  for (auto& row : cov) {
    for (double& c : row) c /= (n - 1.0);
  }
  MonteCarloResult out;
  out.sigma = sigma_from_covariance(cov);
  out.mean.alpha_deg = units::wrap_180_deg(a0[0] + mean[0]);
  out.mean.beta_deg = a0[1] + mean[1];
  out.mean.gamma_deg = a0[2] + mean[2];
  out.mean.oriented = nominal->attitude.oriented;
  out.trials = trials;
  out.failures = failures;
  return out;
}

LevelSightSigma level_sight_sigma(const ReducedObservation& p1, const ReducedObservation& p2,
                                  const ReducedObservation& p3, const InstrumentPrecision& p) {
  // docs/geodesy.md "Precision": vertical error of one point, then pitch and roll closed forms.
  auto sigma_u_m = [&](const ReducedObservation& o) {
    const ObservationSigma s = observation_sigma(o, p);
    const double z = units::deg_to_rad(o.v_deg);
    const double d_m = o.s_m * std::sin(z);
    return std::hypot(d_m * s.v_rad, std::cos(z) * s.s_m);
  };
  const Vec3 x1 = polar_to_neu(p1.hz_deg, p1.v_deg, p1.s_m, 0.0);
  const Vec3 d2 = detail::sub(polar_to_neu(p2.hz_deg, p2.v_deg, p2.s_m, 0.0), x1);
  const Vec3 d3 = detail::sub(polar_to_neu(p3.hz_deg, p3.v_deg, p3.s_m, 0.0), x1);
  const double s12_m = detail::norm(d2);
  const double e3_m = s12_m > 0.0 ? detail::norm(detail::cross(d2, d3)) / s12_m : 0.0;
  LevelSightSigma out;
  if (!(s12_m > 0.0) || !(e3_m > 0.0)) {
    out.beta_deg = out.gamma_deg = std::numeric_limits<double>::infinity();
    return out;
  }
  const double k = detail::dot(d2, d3) / (s12_m * s12_m);  // S13 cos(theta) / S12
  const double su1 = sigma_u_m(p1), su2 = sigma_u_m(p2), su3 = sigma_u_m(p3);
  out.beta_deg = units::rad_to_deg(std::hypot(su1, su2) / s12_m);
  out.gamma_deg = units::rad_to_deg(
      std::sqrt(su3 * su3 + k * k * su2 * su2 + (1.0 - k) * (1.0 - k) * su1 * su1) / e3_m);
  return out;
}

}  // namespace plumb::model
