// SPDX-License-Identifier: Apache-2.0
// Moving means and rates over time windows (smoothing.hpp, docs/alarms.md "Smoothing").
#include "plumb/alarms/smoothing.hpp"

#include <cmath>

namespace plumb::alarms {

void WindowMean::expire(std::int64_t now_ns) {
  if (window_ns_ <= 0) {
    while (samples_.size() > 1) samples_.pop_front();
    return;
  }
  while (!samples_.empty() && samples_.front().t_ns < now_ns - window_ns_) samples_.pop_front();
}

void WindowMean::add(std::int64_t t_ns, const Vec2& v) {
  if (!samples_.empty() && t_ns < samples_.back().t_ns) samples_.clear();  // time went back
  samples_.push_back({t_ns, v});
  expire(t_ns);
}

std::optional<Vec2> WindowMean::mean(std::int64_t now_ns) const {
  if (samples_.empty()) return std::nullopt;
  if (window_ns_ <= 0) return samples_.back().v;
  // Only the samples inside the window ending now count.
  Vec2 sum{0.0, 0.0};
  std::size_t n = 0;
  std::int64_t first = 0, last = 0;
  for (const auto& e : samples_) {
    if (e.t_ns < now_ns - window_ns_) continue;
    if (n == 0) first = e.t_ns;
    last = e.t_ns;
    sum[0] += e.v[0];
    sum[1] += e.v[1];
    ++n;
  }
  if (n == 0 || 2 * (last - first) < window_ns_) return std::nullopt;  // warming up
  return Vec2{sum[0] / static_cast<double>(n), sum[1] / static_cast<double>(n)};
}

void RateOverWindow::add(std::int64_t t_ns, const Vec2& v) {
  if (!history_.empty() && t_ns < history_.back().t_ns) history_.clear();
  history_.push_back({t_ns, v});
  while (history_.size() > 1 && history_.front().t_ns < t_ns - span_ns_) history_.pop_front();
}

std::optional<double> RateOverWindow::per_hour(std::int64_t now_ns) const {
  if (history_.size() < 2) return std::nullopt;
  const auto& a = history_.front();
  const auto& b = history_.back();
  if (b.t_ns < now_ns - span_ns_) return std::nullopt;  // nothing recent
  const std::int64_t dt_ns = b.t_ns - a.t_ns;
  if (dt_ns <= 0 || 2 * dt_ns < span_ns_) return std::nullopt;
  const double hours = static_cast<double>(dt_ns) / 3.6e12;
  return std::hypot(b.v[0] - a.v[0], b.v[1] - a.v[1]) / hours;
}

}  // namespace plumb::alarms
