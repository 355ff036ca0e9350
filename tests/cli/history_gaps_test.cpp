// SPDX-License-Identifier: Apache-2.0
// Where plot history breaks its line (cli/history_gaps.hpp, docs/plots.md "plot history"):
// 2.5 times the larger of the bucket length and the points' median spacing.
#include "history_gaps.hpp"

#include <gtest/gtest.h>

#include <vector>

namespace {

using plumbctl::history_gap_limit_s;

TEST(HistoryGaps, BucketsLongerThanTheSpacingBreakAtTwoAndAHalfBuckets) {
  // Hour rollups of a 1 Hz sensor: one point per 60 s bucket.
  EXPECT_DOUBLE_EQ(history_gap_limit_s({0.0, 60.0, 120.0, 600.0}, 60.0), 150.0);
}

TEST(HistoryGaps, BucketsShorterThanThePollIntervalFollowTheSamples) {
  // 1000 buckets over 42 s of a 1 Hz sensor: 0.042 s buckets, a sample every 1 s. A bound
  // of 2.5 buckets (0.105 s) would break the line at every point; the median spacing is
  // 1 s, so the 1 s steps join and the 5 s silence breaks.
  const std::vector<double> t{0.0, 1.0, 2.0, 3.0, 4.0, 9.0, 10.0, 11.0};
  const double limit_s = history_gap_limit_s(t, 0.042);
  EXPECT_DOUBLE_EQ(limit_s, 2.5);
  EXPECT_LT(1.0, limit_s);
  EXPECT_GT(5.0, limit_s);
}

TEST(HistoryGaps, FewerThanTwoPointsUseTheBucketLength) {
  EXPECT_DOUBLE_EQ(history_gap_limit_s({}, 2.0), 5.0);
  EXPECT_DOUBLE_EQ(history_gap_limit_s({7.0}, 2.0), 5.0);
  EXPECT_DOUBLE_EQ(history_gap_limit_s({7.0}, 0.0), 0.0);
}

}  // namespace
