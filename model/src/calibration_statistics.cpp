// SPDX-License-Identifier: Apache-2.0
// Robust statistics of the calibration estimator (calibration_internal.hpp): median/MAD
// outlier flags, correlation, and the mean and spread of an axis's differences.
#include <algorithm>
#include <cmath>
#include <numeric>

#include "calibration_internal.hpp"
#include "plumb/units.hpp"

namespace plumb::model::calib {

using units::deg_to_rad;
using units::rad_to_deg;

namespace {

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace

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

}  // namespace plumb::model::calib
