// SPDX-License-Identifier: Apache-2.0
// Per-minute and per-hour rollups: mergeable count/mean/M2/min/max accumulators.
//
// Mean and M2 (sum of squared deviations) are combined with the pairwise update of Chan,
// Golub & LeVeque, "Algorithms for computing the sample variance" (1979), eq. 2.1, so a
// batch's partial aggregate merges into the stored row without rescanning samples.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>

#include "plumb/storage/types.hpp"

namespace plumb::storage {

inline constexpr std::int64_t kMinuteS = 60;
inline constexpr std::int64_t kHourS = 3600;

struct AxisAcc {
  std::int64_t n = 0;
  double mean = 0.0;
  double m2 = 0.0;
  double min = std::numeric_limits<double>::infinity();
  double max = -std::numeric_limits<double>::infinity();

  void add(double v) noexcept {
    ++n;
    const double d = v - mean;
    mean += d / static_cast<double>(n);
    m2 += d * (v - mean);
    min = std::fmin(min, v);
    max = std::fmax(max, v);
  }
  void merge(const AxisAcc& o) noexcept {
    if (o.n == 0) return;
    if (n == 0) {
      *this = o;
      return;
    }
    const double na = static_cast<double>(n);
    const double nb = static_cast<double>(o.n);
    const double d = o.mean - mean;
    const double nt = na + nb;
    mean += d * nb / nt;
    m2 += o.m2 + d * d * na * nb / nt;
    n += o.n;
    min = std::fmin(min, o.min);
    max = std::fmax(max, o.max);
  }
  [[nodiscard]] AxisStats stats() const noexcept {
    AxisStats s;
    if (n == 0) return s;
    s.mean_deg = mean;
    s.min_deg = min;
    s.max_deg = max;
    s.std_deg = n > 1 ? std::sqrt(std::fmax(m2, 0.0) / static_cast<double>(n - 1)) : 0.0;
    return s;
  }
};

// One bucket: raw axes over every sample with good raw values, corrected axes over those
// that also carry corrected values.
struct BucketAcc {
  AxisAcc x, y, xt, yt;
  void merge(const BucketAcc& o) noexcept {
    x.merge(o.x);
    y.merge(o.y);
    xt.merge(o.xt);
    yt.merge(o.yt);
  }
};

// Start of the bucket containing utc_ns, in seconds (floor, also before 1970).
inline std::int64_t bucket_start_s(std::int64_t utc_ns, std::int64_t period_s) noexcept {
  const std::int64_t period_ns = period_s * 1'000'000'000;
  std::int64_t q = utc_ns / period_ns;
  if (utc_ns % period_ns < 0) --q;
  return q * period_s;
}

// Whether a (stored, quantised) sample contributes to rollups: no "bad" quality bit and
// finite raw axes. Suspect bits (stuck, unsynced clock, ...) still count.
bool counts_in_rollups(const Sample& s) noexcept;

// Adds a sample's (quantised) values to a bucket.
void accumulate(BucketAcc& acc, const Sample& s) noexcept;

RollupRow to_row(const BucketAcc& acc, const std::string& sensor_id, std::int64_t period_s,
                 std::int64_t bucket_s);

}  // namespace plumb::storage
