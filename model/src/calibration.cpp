// SPDX-License-Identifier: Apache-2.0
// Calibration estimator: additive and mounting models, outlier screen, yaw F-test.
// Model definitions and rules are in calibration.hpp (docs/geodesy.md "Applying a calibration",
// docs/conventions.md §4-§6, the paper's Table 1).
#include "plumb/model/calibration.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <limits>
#include <numeric>

#include "plumb/units.hpp"

namespace plumb::model {
namespace {

using units::deg_to_rad;
using units::rad_to_deg;

// MAD to sigma for normally distributed data (1 / Phi^-1(3/4)).
constexpr double kMadToSigma = 1.4826;
// Below this spread (deg) sessions count as identical whatever the noise.
constexpr double kMinSpreadDeg = 1e-6;

std::string fmt_fixed(double v, int decimals) {
  std::array<char, 64> buf{};
  auto res =
      std::to_chars(buf.data(), buf.data() + buf.size(), v, std::chars_format::fixed, decimals);
  return std::string(buf.data(), res.ptr);
}
std::string fmt_signed(double v, int decimals) {
  std::string s = fmt_fixed(v, decimals);
  return v >= 0 ? "+" + s : s;
}
std::string fmt_p(double p) {
  if (p < 1e-4) return "< 0.0001";
  return fmt_fixed(p, 4);
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// Robust outlier flags on one series: |r - med| > factor * 1.4826 * MAD (calibration.hpp).
std::vector<bool> robust_outliers(const std::vector<double>& r, double factor) {
  std::vector<bool> flags(r.size(), false);
  const double med = median(r);
  std::vector<double> dev(r.size());
  for (std::size_t i = 0; i < r.size(); ++i) dev[i] = std::fabs(r[i] - med);
  const double sigma = kMadToSigma * median(dev);
  // A floor keeps identical noise-free values from flagging rounding differences.
  const double limit = std::max(factor * sigma, 1e-9);
  for (std::size_t i = 0; i < r.size(); ++i)
    if (dev[i] > limit) flags[i] = true;
  return flags;
}

double correlation(const std::vector<double>& a, const std::vector<double>& b) {
  const double n = static_cast<double>(a.size());
  const double ma = std::accumulate(a.begin(), a.end(), 0.0) / n;
  const double mb = std::accumulate(b.begin(), b.end(), 0.0) / n;
  double sab = 0, saa = 0, sbb = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    sab += (a[i] - ma) * (b[i] - mb);
    saa += (a[i] - ma) * (a[i] - ma);
    sbb += (b[i] - mb) * (b[i] - mb);
  }
  return (saa > 0 && sbb > 0) ? sab / std::sqrt(saa * sbb) : 0.0;
}

AxisStats axis_stats(const std::vector<double>& d, const std::vector<bool>& outlier) {
  AxisStats s;
  double sum_all = 0;
  std::vector<double> kept;
  for (std::size_t i = 0; i < d.size(); ++i) {
    sum_all += d[i];
    if (outlier[i])
      s.outliers.push_back(i);
    else
      kept.push_back(d[i]);
  }
  s.mean_all_deg = sum_all / static_cast<double>(d.size());
  s.n = kept.size();
  const double n = static_cast<double>(kept.size());
  s.mean_deg = std::accumulate(kept.begin(), kept.end(), 0.0) / n;
  double ss = 0;
  for (double v : kept) ss += (v - s.mean_deg) * (v - s.mean_deg);
  s.std_deg = kept.size() > 1 ? std::sqrt(ss / (n - 1.0)) : 0.0;  // sample STD (erratum 13)
  s.se_deg = s.std_deg / std::sqrt(n);
  return s;
}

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

struct Prepared {
  std::vector<Eigen::Vector2d> s, t;  // measured / geodetic axis sines
  std::vector<Eigen::Vector2d> w;     // weights per axis (1/rad^2), or 1
  bool weighted = false;
};

// Result of one least-squares fit of t = R2(psi)(s + k) over a subset of sessions.
struct Fit {
  double psi_rad = 0.0;
  Eigen::Vector2d k = Eigen::Vector2d::Zero();
  Eigen::Matrix3d q = Eigen::Matrix3d::Zero();  // (J^T W J)^-1 (psi row/col zero if fixed)
  double rss_w = 0.0;                           // weighted RSS (sine units)
  int dof = 0;
  bool ok = false;
};

Eigen::Matrix2d r2(double psi_rad) {
  const double c = std::cos(psi_rad), sn = std::sin(psi_rad);
  Eigen::Matrix2d r;
  r << c, -sn, sn, c;  // conventions.md §5
  return r;
}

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

std::string join_ids(std::span<const CalibrationSession> sessions,
                     const std::vector<std::size_t>& idx) {
  std::string out;
  for (std::size_t i : idx) {
    if (!out.empty()) out += ", ";
    out += sessions[i].id;
  }
  return out;
}

}  // namespace

// ---- special functions -----------------------------------------------------------------

namespace {
// Continued fraction for I_x(a, b) by the modified Lentz method (Numerical Recipes §6.4).
double beta_cf(double a, double b, double x) noexcept {
  constexpr int kMaxIter = 500;
  constexpr double kEps = 1e-16;
  constexpr double kTiny = 1e-300;
  const double qab = a + b, qap = a + 1.0, qam = a - 1.0;
  double c = 1.0;
  double d = 1.0 - qab * x / qap;
  if (std::fabs(d) < kTiny) d = kTiny;
  d = 1.0 / d;
  double h = d;
  for (int m = 1; m <= kMaxIter; ++m) {
    const double md = m;
    const double m2 = 2.0 * md;
    double aa = md * (b - md) * x / ((qam + m2) * (a + m2));
    d = 1.0 + aa * d;
    if (std::fabs(d) < kTiny) d = kTiny;
    c = 1.0 + aa / c;
    if (std::fabs(c) < kTiny) c = kTiny;
    d = 1.0 / d;
    h *= d * c;
    aa = -(a + md) * (qab + md) * x / ((a + m2) * (qap + m2));
    d = 1.0 + aa * d;
    if (std::fabs(d) < kTiny) d = kTiny;
    c = 1.0 + aa / c;
    if (std::fabs(c) < kTiny) c = kTiny;
    d = 1.0 / d;
    const double del = d * c;
    h *= del;
    if (std::fabs(del - 1.0) < kEps) break;
  }
  return h;
}
}  // namespace

double regularized_incomplete_beta(double a, double b, double x) noexcept {
  if (!(a > 0) || !(b > 0) || !(x >= 0) || !(x <= 1))
    return std::numeric_limits<double>::quiet_NaN();
  if (x == 0.0) return 0.0;
  if (x == 1.0) return 1.0;
  // Prefactor x^a (1-x)^b / (a B(a, b)) (NR eq. 6.4.5-6.4.6).
  const double ln_front =
      std::lgamma(a + b) - std::lgamma(a) - std::lgamma(b) + a * std::log(x) + b * std::log1p(-x);
  const double front = std::exp(ln_front);
  // Use the symmetry I_x(a,b) = 1 - I_{1-x}(b,a) where the fraction converges fast.
  if (x < (a + 1.0) / (a + b + 2.0)) return front * beta_cf(a, b, x) / a;
  return 1.0 - front * beta_cf(b, a, 1.0 - x) / b;
}

double f_distribution_cdf(double x, double d1, double d2) noexcept {
  if (!(d1 > 0) || !(d2 > 0) || std::isnan(x)) return std::numeric_limits<double>::quiet_NaN();
  if (x <= 0) return 0.0;
  if (std::isinf(x)) return 1.0;
  return regularized_incomplete_beta(0.5 * d1, 0.5 * d2, d1 * x / (d1 * x + d2));
}

double f_distribution_sf(double x, double d1, double d2) noexcept {
  if (!(d1 > 0) || !(d2 > 0) || std::isnan(x)) return std::numeric_limits<double>::quiet_NaN();
  if (x <= 0) return 1.0;
  if (std::isinf(x)) return 0.0;
  return regularized_incomplete_beta(0.5 * d2, 0.5 * d1, d2 / (d2 + d1 * x));
}

// ---- estimator ---------------------------------------------------------------------------

namespace {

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

  // 1. Additive model: differences geodetic - measured per axis (paper Table 1).
  std::vector<double> dp(n), dr(n), mp(n), mr(n);
  for (std::size_t i = 0; i < n; ++i) {
    dp[i] = sessions[i].geodetic_pitch_deg - sessions[i].measured_pitch_deg;
    dr[i] = sessions[i].geodetic_roll_deg - sessions[i].measured_roll_deg;
    mp[i] = sessions[i].measured_pitch_deg;
    mr[i] = sessions[i].measured_roll_deg;
  }
  // Per axis: a bad pitch difference does not remove that session's roll difference.
  std::vector<bool> out_p(n, false), out_r(n, false);
  rep.additive.screened = n >= opt.min_sessions_for_screening;
  if (rep.additive.screened) {
    out_p = robust_outliers(standardised(dp, p, 0), opt.mad_factor);
    out_r = robust_outliers(standardised(dr, p, 1), opt.mad_factor);
  }
  rep.additive.pitch = axis_stats(dp, out_p);
  rep.additive.roll = axis_stats(dr, out_r);
  rep.additive.r_dpitch_roll = correlation(dp, mr);
  rep.additive.r_droll_pitch = correlation(dr, mp);

  // 2. Mounting model: fit on all, screen residuals, refit without outliers (one pass).
  MountingFit& m = rep.mounting;
  m.weighted = p.weighted;
  std::vector<std::size_t> idx(n);
  std::iota(idx.begin(), idx.end(), std::size_t{0});
  const bool can_fit_psi = n >= 3;
  Fit f = fit_model(p, idx, can_fit_psi);
  std::vector<bool> mnt_out(n, false);
  m.screened = n >= opt.min_sessions_for_screening && f.ok;
  if (m.screened) {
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
  }
  if (!f.ok) return fail(Errc::internal, "mounting-model least squares did not converge");
  const std::size_t nk = idx.size();

  // Unweighted residual noise (deg) and the tilt spread of the kept sessions.
  double ss_deg = 0;
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
  for (std::size_t i : idx) {
    const Eigen::Vector2d r = residual_deg(sessions[i], p, i, f);
    ss_deg += r.squaredNorm();
    centroid += Eigen::Vector2d(mp[i], mr[i]);
  }
  centroid /= static_cast<double>(nk);
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  for (std::size_t i : idx) {
    const Eigen::Vector2d d = Eigen::Vector2d(mp[i], mr[i]) - centroid;
    cov += d * d.transpose();
  }
  cov /= static_cast<double>(nk);
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);
  m.spread_min_deg = std::sqrt(std::max(0.0, eig.eigenvalues()(0)));
  m.spread_max_deg = std::sqrt(std::max(0.0, eig.eigenvalues()(1)));
  const int dof_psi = 2 * static_cast<int>(nk) - 3;
  m.noise_deg = dof_psi > 0 ? std::sqrt(ss_deg / dof_psi) : 0.0;

  // Estimability rule (calibration.hpp).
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

  // Additive (psi = 0) fit on the same sessions: the nested model of the F-test.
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

  // Residual table.
  for (std::size_t i = 0; i < n; ++i) {
    SessionResidual& r = rep.residuals[i];
    r.id = sessions[i].id;
    r.diff_pitch_deg = dp[i];
    r.diff_roll_deg = dr[i];
    r.additive_pitch_deg = dp[i] - rep.additive.pitch.mean_deg;
    r.additive_roll_deg = dr[i] - rep.additive.roll.mean_deg;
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
  std::string text;
  const auto& ap = rep.additive.pitch;
  const auto& ar = rep.additive.roll;
  const std::string add_corr = "add " + fmt_signed(ap.mean_deg, 4) + " deg to pitch and " +
                               fmt_signed(ar.mean_deg, 4) + " deg to roll";
  if (m.yaw_estimable && m.yaw_significant) {
    rep.recommended = CalibrationModelKind::mounting;
    const double typical_tilt_deg = std::hypot(centroid.x(), centroid.y());
    text = "Use the MOUNTING model. The sensor axes are turned " + fmt_signed(*m.yaw_deg, 2) +
           " deg (+/- " + fmt_fixed(*m.yaw_se_deg, 2) +
           ", clockwise positive) relative to the platform axes; this yaw is significant (F-test " +
           "p = " + fmt_p(*m.yaw_p_value) + "). An additive correction cannot represent it: at " +
           "this calibration's mean tilt of " + fmt_fixed(typical_tilt_deg, 2) +
           " deg it shifts the cross axis by " +
           fmt_fixed(std::fabs(deg_to_rad(*m.yaw_deg)) * typical_tilt_deg, 4) +
           " deg, and the error grows with the tilt. Configure yaw " + fmt_signed(*m.yaw_deg, 3) +
           " deg with offsets pitch " + fmt_signed(m.offset_pitch_deg, 4) + " deg, roll " +
           fmt_signed(m.offset_roll_deg, 4) + " deg.";
  } else {
    rep.recommended = CalibrationModelKind::additive;
    text = "Use the ADDITIVE model: " + add_corr + " readings (standard errors " +
           fmt_fixed(ap.se_deg, 4) + " and " + fmt_fixed(ar.se_deg, 4) + " deg).";
    if (!m.yaw_estimable) {
      text += " The sensor yaw could not be checked: " + m.yaw_not_estimable_reason +
              ". To check it, survey sessions with the platform tilted in at least two " +
              "different directions, by at least " +
              fmt_fixed(std::max(0.1, 10.0 * m.noise_deg), 2) + " deg.";
    } else {
      text += " The fitted sensor yaw " + fmt_signed(*m.yaw_deg, 2) + " deg (+/- " +
              fmt_fixed(*m.yaw_se_deg, 2) +
              ") is not significant (F-test p = " + fmt_p(*m.yaw_p_value) +
              " >= " + fmt_fixed(opt.significance_level, 2) + "), so the simpler model is enough.";
    }
  }
  for (const auto* ax : {&ap, &ar}) {
    if (ax->outliers.empty()) continue;
    text += std::string(" Sessions ") + join_ids(sessions, ax->outliers) +
            " were left out of the " + (ax == &ap ? "pitch" : "roll") +
            " mean as outliers (more than " + fmt_fixed(opt.mad_factor, 0) +
            " robust sigma, 1.4826 MAD, from the median difference): re-check their survey and " +
            "readings.";
  }
  if (!m.outliers.empty())
    text += " Sessions " + join_ids(sessions, m.outliers) +
            " were left out of the mounting fit as outliers (residual more than " +
            fmt_fixed(opt.mad_factor, 0) + " robust sigma from the median).";
  const TemperatureFit& tf = rep.temperature;
  if (tf.estimated && tf.significant)
    text += " The zero offsets drift with temperature (F-test p = " + fmt_p(*tf.p_value) +
            "): configure temp_coeff_x_deg_per_c = " + fmt_signed(*tf.coeff_x_deg_per_c, 5) +
            ", temp_coeff_y_deg_per_c = " + fmt_signed(*tf.coeff_y_deg_per_c, 5) +
            ", temp_ref_c = " + fmt_fixed(*tf.temp_ref_c, 1) + ".";
  else if (tf.estimated)
    text += " No significant temperature drift (F-test p = " + fmt_p(*tf.p_value) + ").";
  else if (tf.temp_span_c)
    text += " Temperature coefficients not estimated: " + tf.not_estimated_reason + ".";
  if (!rep.additive.screened)
    text += " With fewer than " + std::to_string(opt.min_sessions_for_screening) +
            " sessions no outlier screening was possible; survey more sessions.";
  rep.recommendation = std::move(text);
  return rep;
}

}  // namespace plumb::model
