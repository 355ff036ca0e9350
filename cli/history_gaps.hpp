// SPDX-License-Identifier: Apache-2.0
// Where a history plot breaks its line (docs/plots.md "plot history"): between two points
// further apart than kGapSpacings times the usual distance between points, the larger of
// the reply's bucket length and the median spacing of its points. With buckets shorter than
// the sensor's poll interval (a short span: 1000 buckets over 2 minutes of a 1 Hz sensor)
// every stored sample is its own bucket, and a bound on the bucket length alone would break
// the line at every point, so that nothing is drawn.
#pragma once

#include <vector>

namespace plumbctl {

// A gap of more than this many usual spacings breaks the line (the sensor was silent).
inline constexpr double kGapSpacings = 2.5;

// The longest distance in seconds between two consecutive points of `times_s` (ascending)
// that the line still joins: kGapSpacings * max(step_s, median spacing). With fewer than two
// points, kGapSpacings * step_s.
double history_gap_limit_s(const std::vector<double>& times_s, double step_s);

}  // namespace plumbctl
