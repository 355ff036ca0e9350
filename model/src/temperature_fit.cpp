// SPDX-License-Identifier: Apache-2.0
// The temperature fit of the calibration estimator (calibration.hpp, TemperatureFit;
// conventions.md §6 "Temperature"): the zero offsets' drift with temperature, jointly with
// the mounting model, and its F-test.
#include <algorithm>
#include <cmath>
#include <limits>

#include "calibration_internal.hpp"
#include "plumb/units.hpp"

namespace plumb::model::calib {

using units::deg_to_rad;
using units::rad_to_deg;

// Joint fit of t = R2(psi) (s - c dT + k) by Gauss-Newton (psi optional), weighted as the
// mounting fit; see TemperatureFit in calibration.hpp.
TemperatureFit fit_temperature(std::span<const CalibrationSession> sessions, const Prepared& p,
                               const std::vector<std::size_t>& idx, const Fit& base, bool with_psi,
                               const EstimatorOptions& opt) {
  TemperatureFit tf;
  tf.with_yaw = with_psi;
  bool all = !idx.empty();
  double tmin = 1e300, tmax = -1e300, tsum = 0;
  for (std::size_t i : idx) {
    if (!sessions[i].temperature_c) {
      all = false;
      continue;
    }
    const double t = *sessions[i].temperature_c;
    tmin = std::min(tmin, t);
    tmax = std::max(tmax, t);
    tsum += t;
  }
  bool any = false;
  for (const auto& s : sessions) any = any || s.temperature_c.has_value();
  if (!any) {
    tf.not_estimated_reason = "the sessions carry no temperature";
    return tf;
  }
  if (!all) {
    tf.not_estimated_reason = "not every session has a temperature";
    return tf;
  }
  const std::size_t n = idx.size();
  tf.temp_ref_c = tsum / static_cast<double>(n);
  tf.temp_span_c = tmax - tmin;
  const int npar = with_psi ? 5 : 4;
  tf.dof = 2 * static_cast<int>(n) - npar;
  if (!(*tf.temp_span_c >= opt.min_temp_span_c)) {
    tf.not_estimated_reason = "the sessions span only " + fmt_fixed(*tf.temp_span_c, 1) +
                              " deg C; at least " + fmt_fixed(opt.min_temp_span_c, 1) +
                              " deg C are needed";
    return tf;
  }
  if (tf.dof < 2) {
    tf.not_estimated_reason =
        "too few sessions (" + std::to_string(n) + ") for " + std::to_string(npar) + " parameters";
    return tf;
  }
  // Parameters x = (k_x, k_y, c_x, c_y[, psi]).
  Eigen::VectorXd x = Eigen::VectorXd::Zero(npar);
  x(0) = base.k.x();
  x(1) = base.k.y();
  if (with_psi) x(4) = base.psi_rad;
  Eigen::MatrixXd nmat(npar, npar);
  double rss = 0;
  for (int it = 0; it < 20; ++it) {
    nmat.setZero();
    Eigen::VectorXd g = Eigen::VectorXd::Zero(npar);
    rss = 0;
    const double psi = with_psi ? x(4) : 0.0;
    const Eigen::Matrix2d r = r2(psi);
    Eigen::Matrix2d dr;
    dr << -std::sin(psi), -std::cos(psi), std::cos(psi), -std::sin(psi);
    for (std::size_t i : idx) {
      const double dt = *sessions[i].temperature_c - *tf.temp_ref_c;
      const Eigen::Vector2d k(x(0), x(1)), c(x(2), x(3));
      const Eigen::Vector2d u = p.s[i] - c * dt + k;
      const Eigen::Vector2d res = p.t[i] - r * u;
      Eigen::MatrixXd j(2, npar);
      j.block<2, 2>(0, 0) = r;
      j.block<2, 2>(0, 2) = -r * dt;
      if (with_psi) j.col(4) = dr * u;
      const Eigen::Matrix2d w = p.w[i].asDiagonal();
      nmat += j.transpose() * w * j;
      g += j.transpose() * w * res;
      rss += res.dot(w * res);
    }
    const Eigen::FullPivLU<Eigen::MatrixXd> lu(nmat);
    if (lu.rank() < npar || lu.rcond() < 1e-12) {
      tf.not_estimated_reason =
          "the temperature varies with the tilt (collinear): the "
          "coefficients cannot be told apart from the offsets";
      return tf;
    }
    const Eigen::VectorXd step = lu.solve(g);
    x += step;
    if (step.cwiseAbs().maxCoeff() < 1e-14) break;
  }
  // Final RSS at the solution.
  {
    rss = 0;
    const Eigen::Matrix2d r = r2(with_psi ? x(4) : 0.0);
    for (std::size_t i : idx) {
      const double dt = *sessions[i].temperature_c - *tf.temp_ref_c;
      const Eigen::Vector2d u =
          p.s[i] - Eigen::Vector2d(x(2), x(3)) * dt + Eigen::Vector2d(x(0), x(1));
      const Eigen::Vector2d res = p.t[i] - r * u;
      rss += res.dot(p.w[i].asDiagonal() * res);
    }
  }
  const Eigen::MatrixXd q = nmat.inverse();
  const double s02 = rss / tf.dof;
  tf.estimated = true;
  tf.coeff_x_deg_per_c = rad_to_deg(x(2));
  tf.coeff_y_deg_per_c = rad_to_deg(x(3));
  tf.coeff_x_se_deg_per_c = rad_to_deg(std::sqrt(std::max(0.0, q(2, 2) * s02)));
  tf.coeff_y_se_deg_per_c = rad_to_deg(std::sqrt(std::max(0.0, q(3, 3) * s02)));
  const double rss0 = base.rss_w;
  const double f = rss > 0 ? std::max(0.0, (rss0 - rss) / 2.0) / (rss / tf.dof) : 0.0;
  tf.f_statistic = f;
  tf.p_value = rss > 0 ? f_distribution_sf(f, 2.0, tf.dof) : 0.0;
  tf.significant = *tf.p_value < opt.significance_level;
  return tf;
}

}  // namespace plumb::model::calib
