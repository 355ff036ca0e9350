// SPDX-License-Identifier: Apache-2.0
// Recomputes rollups from the stored samples and compares them with the stored rollups
// (shared by the rollup, crash and power-cut tests).
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "plumb/reading.hpp"
#include "plumb/storage/reader.hpp"
#include "plumb/storage/rollup.hpp"
#include "test_util.hpp"

namespace plumb::storage::test {

struct Naive {
  std::vector<double> x, y, xt, yt;
};

inline void expect_axis(const AxisStats& got, const std::vector<double>& v, const char* what,
                        std::int64_t b) {
  ASSERT_FALSE(v.empty());
  double sum = 0;
  for (double d : v) sum += d;
  const double mean = sum / static_cast<double>(v.size());
  double ss = 0;
  for (double d : v) ss += (d - mean) * (d - mean);
  const double sd = v.size() > 1 ? std::sqrt(ss / static_cast<double>(v.size() - 1)) : 0.0;
  EXPECT_NEAR(got.mean_deg, mean, 1e-12) << what << " bucket " << b;
  EXPECT_NEAR(got.std_deg, sd, 1e-10) << what << " bucket " << b;
  EXPECT_DOUBLE_EQ(got.min_deg, *std::min_element(v.begin(), v.end())) << what;
  EXPECT_DOUBLE_EQ(got.max_deg, *std::max_element(v.begin(), v.end())) << what;
}

// Recomputes every rollup of sensor from the stored samples and compares.
inline void expect_rollups_match_raw(Reader& r, const std::string& sensor) {
  auto all = r.samples(sensor, 0, std::numeric_limits<std::int64_t>::max());
  ASSERT_TRUE(all);
  for (std::int64_t period : {kMinuteS, kHourS}) {
    std::map<std::int64_t, Naive> want;
    for (const auto& row : *all) {
      const Sample& s = row.sample;
      if ((s.quality & kQualityBadMask) != 0) continue;
      auto& n = want[bucket_start_s(s.time.utc_ns, period)];
      n.x.push_back(s.x_deg);
      n.y.push_back(s.y_deg);
      if (s.corrected) {
        n.xt.push_back(s.corrected->xt_deg);
        n.yt.push_back(s.corrected->yt_deg);
      }
    }
    auto got = r.rollups(sensor, period, std::numeric_limits<std::int64_t>::min() / 2,
                         std::numeric_limits<std::int64_t>::max());
    ASSERT_TRUE(got);
    ASSERT_EQ(got->size(), want.size()) << "period " << period;
    for (const auto& row : *got) {
      const std::int64_t b = row.start_utc_ns / kSecondNs;
      ASSERT_TRUE(want.count(b)) << b;
      const Naive& n = want[b];
      EXPECT_EQ(row.count, static_cast<std::int64_t>(n.x.size()));
      EXPECT_EQ(row.corrected_count, static_cast<std::int64_t>(n.xt.size()));
      expect_axis(row.x, n.x, "x", b);
      expect_axis(row.y, n.y, "y", b);
      if (!n.xt.empty()) {
        expect_axis(row.xt, n.xt, "xt", b);
        expect_axis(row.yt, n.yt, "yt", b);
      }
    }
  }
}

}  // namespace plumb::storage::test
