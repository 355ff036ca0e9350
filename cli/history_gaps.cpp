// SPDX-License-Identifier: Apache-2.0
// Where a history plot breaks its line (history_gaps.hpp).
#include "history_gaps.hpp"

#include <algorithm>
#include <cstddef>

namespace plumbctl {

double history_gap_limit_s(const std::vector<double>& times_s, double step_s) {
  std::vector<double> spacing_s;
  spacing_s.reserve(times_s.size());
  for (std::size_t i = 1; i < times_s.size(); ++i) spacing_s.push_back(times_s[i] - times_s[i - 1]);
  double usual_s = step_s;
  if (!spacing_s.empty()) {
    const auto mid = spacing_s.begin() + static_cast<std::ptrdiff_t>(spacing_s.size() / 2);
    std::nth_element(spacing_s.begin(), mid, spacing_s.end());
    usual_s = std::max(usual_s, *mid);
  }
  return kGapSpacings * usual_s;
}

}  // namespace plumbctl
