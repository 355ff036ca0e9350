// SPDX-License-Identifier: Apache-2.0
// Weighted least-squares rigid-body fit (Horn/Kabsch start, Gauss-Newton on alpha, beta, gamma, t)
// of a platform layout to measured prisms, with residuals, sigma0, covariance and layout check.
#include "plumb/model/rigid_fit.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Dense>
#include <Eigen/SVD>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <string>

#include "geometry_math.hpp"
#include "plumb/units.hpp"

namespace plumb::model {
namespace {

using Mat6 = Eigen::Matrix<double, 6, 6>;
using Vec6 = Eigen::Matrix<double, 6, 1>;

Eigen::Vector3d to_eigen(const Vec3& v) { return {v[0], v[1], v[2]}; }
Vec3 from_eigen(const Eigen::Vector3d& v) { return {v(0), v(1), v(2)}; }
Eigen::Matrix3d to_eigen(const Mat3& m) {
  Eigen::Matrix3d e;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j)
      e(i, j) = m[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)];
  }
  return e;
}
Mat3 from_eigen(const Eigen::Matrix3d& e) {
  Mat3 m{};
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j)
      m[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)] = e(i, j);
  }
  return m;
}

Eigen::Matrix3d rz(double a) {
  Eigen::Matrix3d m;
  m << std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a), 0, 0, 0, 1;
  return m;
}
Eigen::Matrix3d ry(double b) {
  Eigen::Matrix3d m;
  m << std::cos(b), 0, std::sin(b), 0, 1, 0, -std::sin(b), 0, std::cos(b);
  return m;
}
Eigen::Matrix3d rx(double g) {
  Eigen::Matrix3d m;
  m << 1, 0, 0, 0, std::cos(g), -std::sin(g), 0, std::sin(g), std::cos(g);
  return m;
}
// Derivatives of the elementary rotations of eq. 1.
Eigen::Matrix3d drz(double a) {
  Eigen::Matrix3d m;
  m << -std::sin(a), -std::cos(a), 0, std::cos(a), -std::sin(a), 0, 0, 0, 0;
  return m;
}
Eigen::Matrix3d dry(double b) {
  Eigen::Matrix3d m;
  m << -std::sin(b), 0, std::cos(b), 0, 0, 0, -std::cos(b), 0, -std::sin(b);
  return m;
}
Eigen::Matrix3d drx(double g) {
  Eigen::Matrix3d m;
  m << 0, 0, 0, 0, -std::sin(g), -std::cos(g), 0, std::cos(g), -std::sin(g);
  return m;
}

bool same_id(const std::string& a, const std::string& b) {
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
           return std::toupper(static_cast<unsigned char>(x)) ==
                  std::toupper(static_cast<unsigned char>(y));
         });
}

// Coincident / collinear / spacing checks on a point set ("layout" or "measured").
GeoResult<bool> check_points(const std::vector<Eigen::Vector3d>& pts,
                             const std::vector<std::string>& names, const FitOptions& o,
                             const std::string& what) {
  const std::size_t n = pts.size();
  double max_dist_m = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = i + 1; j < n; ++j) {
      const double d = (pts[i] - pts[j]).norm();
      if (d < o.coincident_tol_m) {
        return fail(GeometryErrc::coincident_prisms,
                    what + ": prisms '" + names[i] + "' and '" + names[j] + "' coincide");
      }
      max_dist_m = std::max(max_dist_m, d);
    }
  }
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : pts) c += p;
  c /= static_cast<double>(n);
  Eigen::MatrixXd m(3, static_cast<Eigen::Index>(n));
  for (std::size_t i = 0; i < n; ++i) m.col(static_cast<Eigen::Index>(i)) = pts[i] - c;
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(m, Eigen::ComputeThinU);
  const Eigen::Vector3d sv = svd.singularValues();
  if (sv(1) < o.collinear_tol * sv(0)) {
    return fail(GeometryErrc::collinear_prisms,
                what + ": the prisms are collinear; the rotation about their line is undetermined");
  }
  // Width: the largest distance of a point from the principal line.
  const Eigen::Vector3d axis = svd.matrixU().col(0);
  double width_m = 0.0;
  for (const auto& p : pts) {
    const Eigen::Vector3d q = p - c;
    width_m = std::max(width_m, (q - q.dot(axis) * axis).norm());
  }
  if (max_dist_m < o.min_spacing_m || width_m < o.min_spacing_m) {
    return fail(GeometryErrc::spacing_too_small,
                what + ": prism spacing below " + std::to_string(o.min_spacing_m) + " m (extent " +
                    std::to_string(max_dist_m) + " m, width " + std::to_string(width_m) + " m)");
  }
  return true;
}

}  // namespace

GeoResult<bool> validate_layout(std::span<const LayoutPoint> layout, const FitOptions& options) {
  if (layout.size() < 3) {
    return fail(GeometryErrc::too_few_prisms,
                "a layout needs at least three prisms, got " + std::to_string(layout.size()));
  }
  std::vector<Eigen::Vector3d> pts;
  std::vector<std::string> names;
  for (std::size_t i = 0; i < layout.size(); ++i) {
    if (layout[i].prism.empty()) {
      return fail(GeometryErrc::invalid_argument, "layout: empty prism id");
    }
    if (!detail::finite(layout[i].p_m)) {
      return fail(GeometryErrc::non_finite_value,
                  "layout: prism '" + layout[i].prism + "' has non-finite coordinates");
    }
    for (std::size_t j = 0; j < i; ++j) {
      if (same_id(layout[i].prism, layout[j].prism)) {
        return fail(GeometryErrc::duplicate_prism,
                    "layout: prism '" + layout[i].prism + "' appears twice");
      }
    }
    pts.push_back(to_eigen(layout[i].p_m));
    names.push_back(layout[i].prism);
  }
  if (auto ok = check_points(pts, names, options, "layout"); !ok) return ok;
  // conventions §3: P3 at E_PT > 0 of the line P1->P2 (seen from above, E 90 deg clockwise of N).
  const LayoutPoint* p[3] = {nullptr, nullptr, nullptr};
  const char* const ids[3] = {kPrism1, kPrism2, kPrism3};
  for (const auto& lp : layout) {
    for (int k = 0; k < 3; ++k) {
      if (same_id(lp.prism, ids[k])) p[k] = &lp;
    }
  }
  if (p[0] && p[1] && p[2]) {
    const Vec3 d2 = detail::sub(p[1]->p_m, p[0]->p_m);
    const Vec3 d3 = detail::sub(p[2]->p_m, p[0]->p_m);
    if (d2[0] * d3[1] - d2[1] * d3[0] < 0.0) {
      return fail(GeometryErrc::wrong_side,
                  "layout: P3 is on the -E_PT side of P1->P2: relabel P2 and P3");
    }
  }
  return true;
}

GeoResult<RigidFit> fit_rigid(std::span<const ReducedObservation> observations,
                              std::span<const LayoutPoint> layout, std::optional<double> omega_deg,
                              const InstrumentPrecision& precision, const FitOptions& options) {
  if (omega_deg && !std::isfinite(*omega_deg)) {
    return fail(GeometryErrc::non_finite_value, "non-finite circle orientation omega");
  }
  if (auto ok = validate_precision(precision); !ok) return unexpected(std::move(ok).error());
  if (auto ok = validate_layout(layout, options); !ok) return unexpected(std::move(ok).error());
  const double omega = omega_deg.value_or(0.0);

  // Match observations to the layout.
  std::vector<Eigen::Vector3d> x, p;
  std::vector<Eigen::Matrix3d> cov, weight;
  std::vector<std::string> names;
  for (std::size_t i = 0; i < observations.size(); ++i) {
    const ReducedObservation& o = observations[i];
    for (std::size_t j = 0; j < i; ++j) {
      if (same_id(o.prism, observations[j].prism)) {
        return fail(GeometryErrc::duplicate_prism, "prism '" + o.prism +
                                                       "' observed twice "
                                                       "(reduce_observations averages repeats)");
      }
    }
    const auto it = std::find_if(layout.begin(), layout.end(),
                                 [&](const LayoutPoint& lp) { return same_id(lp.prism, o.prism); });
    if (it == layout.end()) {
      return fail(GeometryErrc::unknown_prism, "prism '" + o.prism + "' is not in the layout");
    }
    if (!std::isfinite(o.hz_deg) || !std::isfinite(o.v_deg) || !std::isfinite(o.s_m)) {
      return fail(GeometryErrc::non_finite_value, "prism '" + o.prism + "': non-finite value");
    }
    if (o.s_m <= 0.0) {
      return fail(GeometryErrc::non_positive_distance,
                  "prism '" + o.prism + "': slope distance must be > 0 m");
    }
    x.push_back(to_eigen(polar_to_neu(o.hz_deg, o.v_deg, o.s_m, omega)));  // eq. 3
    p.push_back(to_eigen(it->p_m));
    const Eigen::Matrix3d c = to_eigen(point_covariance_m2(o, precision, omega));
    Eigen::LLT<Eigen::Matrix3d> llt(c);
    if (llt.info() != Eigen::Success || c.determinant() <= 0.0) {
      return fail(GeometryErrc::invalid_precision,
                  "prism '" + o.prism +
                      "': singular point covariance (the fit needs angle and "
                      "distance sigmas > 0)");
    }
    cov.push_back(c);
    weight.push_back(llt.solve(Eigen::Matrix3d::Identity()));
    names.push_back(o.prism);
  }
  const std::size_t n = x.size();
  if (n < 3) {
    return fail(GeometryErrc::too_few_prisms,
                "the fit needs at least three observed layout prisms, got " + std::to_string(n));
  }
  if (auto ok = check_points(p, names, options, "layout (observed prisms)"); !ok) {
    return unexpected(std::move(ok).error());
  }
  if (auto ok = check_points(x, names, options, "measured prisms"); !ok) {
    return unexpected(std::move(ok).error());
  }

  // Start: Horn/Kabsch, R = V diag(1, 1, det(V U^T)) U^T from H = sum (p - pbar)(x - xbar)^T.
  Eigen::Vector3d pbar = Eigen::Vector3d::Zero(), xbar = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    pbar += p[i];
    xbar += x[i];
  }
  pbar /= static_cast<double>(n);
  xbar /= static_cast<double>(n);
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < n; ++i) h += (p[i] - pbar) * (x[i] - xbar).transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0.0 ? -1.0 : 1.0;
  const Eigen::Matrix3d r0 = svd.matrixV() * d * svd.matrixU().transpose();
  const Attitude start = attitude_from_matrix(from_eigen(r0));
  Vec6 theta;
  theta << units::deg_to_rad(start.alpha_deg), units::deg_to_rad(start.beta_deg),
      units::deg_to_rad(start.gamma_deg), xbar - r0 * pbar;

  // Gauss-Newton: f_i(theta) = t + R p_i, A_i = df_i/dtheta, (sum A^T W A) dtheta = sum A^T W r.
  Mat6 normal = Mat6::Zero();
  int iter = 0;
  bool converged = false;
  while (iter < options.max_iterations) {
    ++iter;
    const double a = theta(0), b = theta(1), g = theta(2);
    const Eigen::Matrix3d r = rz(a) * ry(b) * rx(g);
    const Eigen::Matrix3d ra = drz(a) * ry(b) * rx(g);
    const Eigen::Matrix3d rb = rz(a) * dry(b) * rx(g);
    const Eigen::Matrix3d rg = rz(a) * ry(b) * drx(g);
    normal.setZero();
    Vec6 rhs = Vec6::Zero();
    for (std::size_t i = 0; i < n; ++i) {
      Eigen::Matrix<double, 3, 6> jac;
      jac.col(0) = ra * p[i];
      jac.col(1) = rb * p[i];
      jac.col(2) = rg * p[i];
      jac.rightCols<3>() = Eigen::Matrix3d::Identity();
      const Eigen::Vector3d res = x[i] - theta.tail<3>() - r * p[i];
      normal += jac.transpose() * weight[i] * jac;
      rhs += jac.transpose() * weight[i] * res;
    }
    Eigen::LDLT<Mat6> ldlt(normal);
    if (ldlt.info() != Eigen::Success) {
      return fail(GeometryErrc::collinear_prisms, "singular normal equations");
    }
    const Vec6 step = ldlt.solve(rhs);
    if (!step.allFinite()) {
      return fail(GeometryErrc::no_convergence, "non-finite Gauss-Newton step");
    }
    theta += step;
    if (step.head<3>().cwiseAbs().maxCoeff() < options.step_tol_rad) {
      converged = true;
      break;
    }
  }
  if (!converged) {
    return fail(GeometryErrc::no_convergence, "Gauss-Newton did not converge in " +
                                                  std::to_string(options.max_iterations) +
                                                  " iterations");
  }

  const Eigen::Matrix3d r = rz(theta(0)) * ry(theta(1)) * rx(theta(2));
  if (r(2, 2) <= 0.0) {  // U_PT points down: the measured P3 is mirrored relative to the layout
    return fail(GeometryErrc::wrong_side,
                "the fitted platform normal points down: the measured prisms are the mirror "
                "image of the layout (P2/P3 swapped?)");
  }
  RigidFit fit;
  fit.attitude = attitude_from_matrix(from_eigen(r));  // canonical angles, |beta| < 90
  fit.attitude.oriented = omega_deg.has_value();
  fit.translation_m = from_eigen(Eigen::Vector3d(theta.tail<3>()));
  fit.iterations = iter;
  fit.redundancy = static_cast<int>(3 * n) - 6;
  double vtpv = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d e = x[i] - theta.tail<3>() - r * p[i];
    const double q = e.dot(weight[i] * e);
    vtpv += q;
    fit.residuals.push_back(PrismResidual{names[i], from_eigen(e), e.norm(), std::sqrt(q)});
  }
  fit.sigma0 = std::sqrt(vtpv / fit.redundancy);
  // Covariance of the angles: (A^T W A)^-1 at the solution, rad^2 -> deg^2.
  const Mat6 qxx = normal.ldlt().solve(Mat6::Identity());
  Mat3 cov_deg2{};
  for (std::size_t i = 0; i < 3; ++i) {
    for (std::size_t j = 0; j < 3; ++j) {
      cov_deg2[i][j] = qxx(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) *
                       units::kDegPerRad * units::kDegPerRad;
    }
  }
  fit.sigma.covariance_deg2 = cov_deg2;
  fit.sigma.alpha_deg = std::sqrt(cov_deg2[0][0]);
  fit.sigma.beta_deg = std::sqrt(cov_deg2[1][1]);
  fit.sigma.gamma_deg = std::sqrt(cov_deg2[2][2]);
  if (options.max_sigma_deg > 0.0 &&
      !(std::max(fit.sigma.beta_deg, fit.sigma.gamma_deg) <= options.max_sigma_deg)) {
    return fail(GeometryErrc::spacing_too_small,
                "prism spacing too small for this distance: 1-sigma pitch " +
                    std::to_string(fit.sigma.beta_deg) + " deg, roll " +
                    std::to_string(fit.sigma.gamma_deg) + " deg (limit " +
                    std::to_string(options.max_sigma_deg) + " deg)");
  }

  // Layout check: measured distances against the layout (the real "control", erratum 10).
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = i + 1; j < n; ++j) {
      const Eigen::Vector3d dx = x[i] - x[j];
      const double measured_m = dx.norm();
      const double layout_m = (p[i] - p[j]).norm();
      const Eigen::Vector3d u = dx / measured_m;
      const double sigma_m = std::sqrt(u.dot((cov[i] + cov[j]) * u));
      DistanceCheck dc{names[i], names[j], measured_m, layout_m, measured_m - layout_m,
                       sigma_m,  true};
      dc.ok = std::fabs(dc.diff_m) <= options.check_k_sigma * sigma_m;
      fit.layout_ok = fit.layout_ok && dc.ok;
      fit.layout_check.push_back(dc);
    }
  }
  return fit;
}

}  // namespace plumb::model
