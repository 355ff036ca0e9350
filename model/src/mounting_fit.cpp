// SPDX-License-Identifier: Apache-2.0
// The mounting model t = R2(psi)(s + k) of the calibration estimator (calibration.hpp,
// conventions.md §4-§5): the sessions as axis sines and weights, and its weighted
// Gauss-Newton least squares with psi fitted or fixed.
#include <algorithm>
#include <cmath>

#include "calibration_internal.hpp"
#include "plumb/units.hpp"

namespace plumb::model::calib {

using units::deg_to_rad;
using units::rad_to_deg;

// Axis-tilt sines of a pitch/roll pair (conventions.md §4): (-sin b, cos b sin g).
Eigen::Vector2d axis_sines(double beta_deg, double gamma_deg) {
  const double b = deg_to_rad(beta_deg), g = deg_to_rad(gamma_deg);
  return {-std::sin(b), std::cos(b) * std::sin(g)};
}

// Inverse of axis_sines: pitch/roll (deg) of axis-tilt sines.
void pitch_roll_of(const Eigen::Vector2d& t, double* beta_deg, double* gamma_deg) {
  const double b = std::asin(std::clamp(-t.x(), -1.0, 1.0));
  *beta_deg = rad_to_deg(b);
  *gamma_deg = rad_to_deg(std::asin(std::clamp(t.y() / std::cos(b), -1.0, 1.0)));
}

Eigen::Matrix2d r2(double psi_rad) {
  const double c = std::cos(psi_rad), sn = std::sin(psi_rad);
  Eigen::Matrix2d r;
  r << c, -sn, sn, c;  // conventions.md §5
  return r;
}

namespace {

// The weighted normal equations of the mounting model t = R(psi) (s + k) at (psi, k):
// J^T W J and J^T W r over the sessions idx, and the weighted residual sum of squares.
struct Normal {
  Eigen::Matrix3d jtj = Eigen::Matrix3d::Zero();
  Eigen::Vector3d jtr = Eigen::Vector3d::Zero();
  double rss_w = 0;
};

Normal normal_equations(const Prepared& p, const std::vector<std::size_t>& idx, double psi_rad,
                        const Eigen::Vector2d& k) {
  Normal n;
  const Eigen::Matrix2d r = r2(psi_rad);
  Eigen::Matrix2d dr;  // dR/dpsi
  dr << -std::sin(psi_rad), -std::cos(psi_rad), std::cos(psi_rad), -std::sin(psi_rad);
  for (std::size_t i : idx) {
    const Eigen::Vector2d a = p.s[i] + k;
    const Eigen::Vector2d res = p.t[i] - r * a;
    Eigen::Matrix<double, 2, 3> j;
    j.col(0) = dr * a;
    j.rightCols<2>() = r;
    const Eigen::Matrix2d wm = p.w[i].asDiagonal();
    n.jtj += j.transpose() * wm * j;
    n.jtr += j.transpose() * wm * res;
    n.rss_w += res.dot(wm * res);
  }
  return n;
}

}  // namespace

Fit fit_model(const Prepared& p, const std::vector<std::size_t>& idx, bool with_psi) {
  Fit f;
  // Start: psi = 0, k = weighted mean of t - s (the psi = 0 solution, exact when fixed).
  Eigen::Vector2d num = Eigen::Vector2d::Zero(), den = Eigen::Vector2d::Zero();
  for (std::size_t i : idx) {
    num += p.w[i].cwiseProduct(p.t[i] - p.s[i]);
    den += p.w[i];
  }
  f.k = num.cwiseQuotient(den);
  const int n_par = with_psi ? 3 : 2;
  f.dof = 2 * static_cast<int>(idx.size()) - n_par;
  // Gauss-Newton on (psi, k_x, k_y); converges in a few steps for small angles.
  for (int iter = 0; iter < 50; ++iter) {
    const Normal n = normal_equations(p, idx, f.psi_rad, f.k);
    f.rss_w = n.rss_w;
    Eigen::Vector3d step = Eigen::Vector3d::Zero();
    if (with_psi) {
      step = n.jtj.ldlt().solve(n.jtr);
    } else {
      step.tail<2>() = n.jtj.bottomRightCorner<2, 2>().ldlt().solve(n.jtr.tail<2>());
    }
    if (!step.allFinite()) return f;
    f.psi_rad += step(0);
    f.k += step.tail<2>();
    if (step.cwiseAbs().maxCoeff() < 1e-15) break;
  }
  // Final RSS and normal matrix at the solution.
  const Normal n = normal_equations(p, idx, f.psi_rad, f.k);
  const Eigen::Matrix3d& jtj = n.jtj;
  f.rss_w = n.rss_w;
  if (with_psi) {
    f.q = jtj.inverse();
  } else {
    f.q.bottomRightCorner<2, 2>() = jtj.bottomRightCorner<2, 2>().inverse();
  }
  f.ok = f.q.allFinite() && std::isfinite(f.rss_w);
  return f;
}

// Pitch/roll residuals (deg) of session i under a fit: geodetic - prediction.
Eigen::Vector2d residual_deg(const CalibrationSession& s, const Prepared& p, std::size_t i,
                             const Fit& f) {
  double b = 0, g = 0;
  pitch_roll_of(r2(f.psi_rad) * (p.s[i] + f.k), &b, &g);
  return {s.geodetic_pitch_deg - b, s.geodetic_roll_deg - g};
}

Result<Prepared> prepare(std::span<const CalibrationSession> sessions) {
  Prepared p;
  const auto& first = sessions.front();
  const bool has_mp = first.measured_pitch_std_deg.has_value();
  const bool has_mr = first.measured_roll_std_deg.has_value();
  const bool has_gp = first.geodetic_pitch_sigma_deg.has_value();
  const bool has_gr = first.geodetic_roll_sigma_deg.has_value();
  p.weighted = has_mp || has_mr || has_gp || has_gr;
  for (const auto& s : sessions) {
    const double vals[] = {s.measured_pitch_deg, s.measured_roll_deg, s.geodetic_pitch_deg,
                           s.geodetic_roll_deg};
    for (double v : vals)
      if (!std::isfinite(v) || std::fabs(v) >= 60.0)
        return fail(Errc::invalid_argument,
                    "session " + s.id + ": pitch/roll must be finite and below 60 deg");
    if (s.measured_pitch_std_deg.has_value() != has_mp ||
        s.measured_roll_std_deg.has_value() != has_mr ||
        s.geodetic_pitch_sigma_deg.has_value() != has_gp ||
        s.geodetic_roll_sigma_deg.has_value() != has_gr)
      return fail(Errc::invalid_argument,
                  "session " + s.id + ": sigma values must be given for every session or none");
    auto var = [](const std::optional<double>& a, const std::optional<double>& b, double* out) {
      double v = 0;
      for (const auto* o : {&a, &b}) {
        if (!o->has_value()) continue;
        const double sd = **o;
        if (!std::isfinite(sd) || sd < 0) return false;
        v += deg_to_rad(sd) * deg_to_rad(sd);
      }
      *out = v;
      return true;
    };
    Eigen::Vector2d w(1.0, 1.0);
    if (p.weighted) {
      double vx = 0, vy = 0;
      if (!var(s.measured_pitch_std_deg, s.geodetic_pitch_sigma_deg, &vx) ||
          !var(s.measured_roll_std_deg, s.geodetic_roll_sigma_deg, &vy))
        return fail(Errc::invalid_argument,
                    "session " + s.id + ": a sigma is negative or not finite");
      // The x axis carries pitch (X = -beta), the y axis roll (conventions.md §4).
      if (!(vx > 0) || !(vy > 0))
        return fail(Errc::invalid_argument,
                    "session " + s.id + ": total sigma is zero; weights need sigma > 0");
      w = {1.0 / vx, 1.0 / vy};
    }
    p.s.push_back(axis_sines(s.measured_pitch_deg, s.measured_roll_deg));
    p.t.push_back(axis_sines(s.geodetic_pitch_deg, s.geodetic_roll_deg));
    p.w.push_back(w);
  }
  return p;
}

// Residuals in units of their stated sigma when sigmas are given (so that a session with a
// long sight and a large sigma is not mistaken for an outlier), unchanged otherwise.
std::vector<double> standardised(std::vector<double> r, const Prepared& p, int axis) {
  if (!p.weighted) return r;
  for (std::size_t i = 0; i < r.size(); ++i) r[i] *= std::sqrt(p.w[i](axis));
  return r;
}

}  // namespace plumb::model::calib
