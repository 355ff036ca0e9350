// SPDX-License-Identifier: Apache-2.0
// Calibration estimator: additive and mounting models, outlier screen, yaw F-test.
// Model definitions and rules are in calibration.hpp (docs/geodesy.md "Applying a calibration",
// docs/conventions.md §4-§6, the paper's Table 1). The pieces it calls are declared in
// calibration_internal.hpp; the recommendation's English is calibration_recommendation.cpp's.
#include "plumb/model/calibration.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "calibration_internal.hpp"
#include "plumb/units.hpp"

namespace plumb::model {
namespace {

using namespace calib;
using units::rad_to_deg;

// Per session: geodetic - measured pitch and roll, and the measured pitch and roll (deg).
struct Differences {
  std::vector<double> dp, dr, mp, mr;
};

Differences differences(std::span<const CalibrationSession> sessions) {
  const std::size_t n = sessions.size();
  Differences d{std::vector<double>(n), std::vector<double>(n), std::vector<double>(n),
                std::vector<double>(n)};
  for (std::size_t i = 0; i < n; ++i) {
    d.dp[i] = sessions[i].geodetic_pitch_deg - sessions[i].measured_pitch_deg;
    d.dr[i] = sessions[i].geodetic_roll_deg - sessions[i].measured_roll_deg;
    d.mp[i] = sessions[i].measured_pitch_deg;
    d.mr[i] = sessions[i].measured_roll_deg;
  }
  return d;
}

// 1. Additive model: differences geodetic - measured per axis (paper Table 1). Per axis: a
// bad pitch difference does not remove that session's roll difference.
void fit_additive(const Differences& d, const Prepared& p, const EstimatorOptions& opt,
                  AdditiveFit& a, std::vector<bool>& out_p, std::vector<bool>& out_r) {
  const std::size_t n = d.dp.size();
  out_p.assign(n, false);
  out_r.assign(n, false);
  a.screened = n >= opt.min_sessions_for_screening;
  if (a.screened) {
    out_p = robust_outliers(standardised(d.dp, p, 0), opt.mad_factor);
    out_r = robust_outliers(standardised(d.dr, p, 1), opt.mad_factor);
  }
  a.pitch = axis_stats(d.dp, out_p);
  a.roll = axis_stats(d.dr, out_r);
  a.r_dpitch_roll = correlation(d.dp, d.mr);
  a.r_droll_pitch = correlation(d.dr, d.mp);
}

// 2. Mounting model: fit on all, screen residuals, refit without outliers (one pass). idx
// becomes the kept sessions, mnt_out flags the left-out ones.
Fit fit_mounting(std::span<const CalibrationSession> sessions, const Prepared& p,
                 const EstimatorOptions& opt, bool can_fit_psi, MountingFit& m,
                 std::vector<std::size_t>& idx, std::vector<bool>& mnt_out) {
  const std::size_t n = sessions.size();
  idx.resize(n);
  std::iota(idx.begin(), idx.end(), std::size_t{0});
  Fit f = fit_model(p, idx, can_fit_psi);
  mnt_out.assign(n, false);
  m.screened = n >= opt.min_sessions_for_screening && f.ok;
  if (!m.screened) return f;
  std::vector<double> rp(n), rr(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d r = residual_deg(sessions[i], p, i, f);
    rp[i] = r.x();
    rr[i] = r.y();
  }
  const std::vector<bool> op = robust_outliers(standardised(rp, p, 0), opt.mad_factor);
  const std::vector<bool> orr = robust_outliers(standardised(rr, p, 1), opt.mad_factor);
  for (std::size_t i = 0; i < n; ++i) mnt_out[i] = op[i] || orr[i];
  const auto n_out = static_cast<std::size_t>(std::count(mnt_out.begin(), mnt_out.end(), true));
  if (n_out > 0 && n - n_out >= 3) {
    std::vector<std::size_t> kept;
    for (std::size_t i = 0; i < n; ++i)
      if (!mnt_out[i])
        kept.push_back(i);
      else
        m.outliers.push_back(i);
    idx = kept;
    f = fit_model(p, idx, can_fit_psi);
  } else {
    std::fill(mnt_out.begin(), mnt_out.end(), false);
  }
  return f;
}

// Unweighted residual noise (deg) and the tilt spread of the kept sessions, into m; returns
// the kept sessions' mean measured (pitch, roll).
Eigen::Vector2d noise_and_spread(std::span<const CalibrationSession> sessions, const Prepared& p,
                                 const Differences& d, const std::vector<std::size_t>& idx,
                                 const Fit& f, MountingFit& m) {
  const std::size_t nk = idx.size();
  double ss_deg = 0;
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
  for (std::size_t i : idx) {
    const Eigen::Vector2d r = residual_deg(sessions[i], p, i, f);
    ss_deg += r.squaredNorm();
    centroid += Eigen::Vector2d(d.mp[i], d.mr[i]);
  }
  centroid /= static_cast<double>(nk);
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  for (std::size_t i : idx) {
    const Eigen::Vector2d dev = Eigen::Vector2d(d.mp[i], d.mr[i]) - centroid;
    cov += dev * dev.transpose();
  }
  cov /= static_cast<double>(nk);
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);
  m.spread_min_deg = std::sqrt(std::max(0.0, eig.eigenvalues()(0)));
  m.spread_max_deg = std::sqrt(std::max(0.0, eig.eigenvalues()(1)));
  const int dof_psi = 2 * static_cast<int>(nk) - 3;
  m.noise_deg = dof_psi > 0 ? std::sqrt(ss_deg / dof_psi) : 0.0;
  return centroid;
}

// Estimability rule (calibration.hpp).
void judge_yaw_estimable(bool can_fit_psi, const EstimatorOptions& opt, MountingFit& m) {
  if (!can_fit_psi) {
    m.yaw_not_estimable_reason = "fewer than 3 sessions";
  } else if (!(m.spread_min_deg > kMinSpreadDeg) ||
             !(m.spread_min_deg > opt.yaw_spread_factor * m.noise_deg)) {
    m.yaw_not_estimable_reason =
        "the sessions' tilts spread by only " + fmt_fixed(m.spread_min_deg, 4) +
        " deg in their least-spread direction (" + fmt_fixed(m.spread_max_deg, 4) +
        " deg in the other), not more than " + fmt_fixed(opt.yaw_spread_factor, 0) +
        " x the residual noise " + fmt_fixed(m.noise_deg, 4) +
        " deg: all sessions share one tilt direction";
  } else {
    m.yaw_estimable = true;
  }
}

// The offsets (and, when estimable, the yaw with its F-test against the additive psi = 0 fit
// of the same sessions, the nested model) into m; returns the fit used for the residuals.
Fit mounting_parameters(const Prepared& p, const std::vector<std::size_t>& idx, const Fit& f,
                        const EstimatorOptions& opt, MountingFit& m) {
  const Fit f0 = fit_model(p, idx, false);
  const Fit& used = m.yaw_estimable ? f : f0;
  const double s02 = used.dof > 0 ? used.rss_w / used.dof : 0.0;
  m.sigma0 = p.weighted ? std::sqrt(s02) : rad_to_deg(std::sqrt(s02));
  m.dof = used.dof;
  const double se_kx = std::sqrt(used.q(1, 1) * s02);
  const double se_ky = std::sqrt(used.q(2, 2) * s02);
  const double kx = std::clamp(used.k.x(), -1.0, 1.0), ky = std::clamp(used.k.y(), -1.0, 1.0);
  m.offset_x_deg = rad_to_deg(std::asin(kx));
  m.offset_y_deg = rad_to_deg(std::asin(ky));
  m.offset_pitch_deg = -m.offset_x_deg;  // k_beta = -k_x (calibration.hpp)
  m.offset_roll_deg = m.offset_y_deg;    // k_gamma = k_y
  m.offset_pitch_se_deg = rad_to_deg(se_kx / std::sqrt(1.0 - kx * kx));
  m.offset_roll_se_deg = rad_to_deg(se_ky / std::sqrt(1.0 - ky * ky));
  if (m.yaw_estimable) {
    m.yaw_deg = rad_to_deg(f.psi_rad);
    m.yaw_se_deg = rad_to_deg(std::sqrt(f.q(0, 0) * s02));
    const double rss1 = f.rss_w, rss0 = std::max(f0.rss_w, rss1);
    double fstat = 0, pval = 1;
    if (rss1 > 0) {
      fstat = (rss0 - rss1) / (rss1 / f.dof);
      pval = f_distribution_sf(fstat, 1.0, f.dof);
    } else if (rss0 > 0) {
      fstat = std::numeric_limits<double>::infinity();
      pval = 0.0;
    }
    m.f_statistic = fstat;
    m.yaw_p_value = pval;
    m.yaw_significant = pval < opt.significance_level;
  }
  return used;
}

}  // namespace

Result<CalibrationReport> estimate_calibration(std::span<const CalibrationSession> sessions,
                                               const EstimatorOptions& opt) {
  const std::size_t n = sessions.size();
  if (n < 2)
    return fail(Errc::invalid_argument,
                "need at least 2 calibration sessions, got " + std::to_string(n));
  auto prep = prepare(sessions);
  if (!prep) return unexpected(prep.error());
  const Prepared& p = *prep;

  CalibrationReport rep;
  rep.residuals.resize(n);
  const Differences d = differences(sessions);
  std::vector<bool> out_p, out_r;
  fit_additive(d, p, opt, rep.additive, out_p, out_r);

  MountingFit& m = rep.mounting;
  m.weighted = p.weighted;
  const bool can_fit_psi = n >= 3;
  std::vector<std::size_t> idx;
  std::vector<bool> mnt_out;
  const Fit f = fit_mounting(sessions, p, opt, can_fit_psi, m, idx, mnt_out);
  if (!f.ok) return fail(Errc::internal, "mounting-model least squares did not converge");
  const Eigen::Vector2d centroid = noise_and_spread(sessions, p, d, idx, f, m);
  judge_yaw_estimable(can_fit_psi, opt, m);
  const Fit used = mounting_parameters(p, idx, f, opt, m);

  // Residual table.
  for (std::size_t i = 0; i < n; ++i) {
    SessionResidual& r = rep.residuals[i];
    r.id = sessions[i].id;
    r.diff_pitch_deg = d.dp[i];
    r.diff_roll_deg = d.dr[i];
    r.additive_pitch_deg = d.dp[i] - rep.additive.pitch.mean_deg;
    r.additive_roll_deg = d.dr[i] - rep.additive.roll.mean_deg;
    const Eigen::Vector2d mres = residual_deg(sessions[i], p, i, used);
    r.mounting_pitch_deg = mres.x();
    r.mounting_roll_deg = mres.y();
    r.additive_pitch_outlier = out_p[i];
    r.additive_roll_outlier = out_r[i];
    r.mounting_outlier = mnt_out[i];
  }

  // 2b. Temperature coefficients (calibration.hpp TemperatureFit).
  rep.temperature = fit_temperature(sessions, p, idx, used, m.yaw_estimable, opt);

  // 3. Recommendation, in words a technician can act on.
  rep.recommended = m.yaw_estimable && m.yaw_significant ? CalibrationModelKind::mounting
                                                         : CalibrationModelKind::additive;
  rep.recommendation =
      recommendation_text(sessions, rep, opt, std::hypot(centroid.x(), centroid.y()));
  return rep;
}

}  // namespace plumb::model
