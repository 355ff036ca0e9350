// SPDX-License-Identifier: Apache-2.0
// Moving means and rates over time windows (smoothing.hpp, docs/alarms.md "Smoothing").
#include "plumb/alarms/smoothing.hpp"

#include <chrono>
#include <cmath>

namespace plumb::alarms {

void WindowMean::expire(MonoTime now) {
  if (window_ <= Nanos::zero()) {
    while (samples_.size() > 1) samples_.pop_front();
    return;
  }
  while (!samples_.empty() && samples_.front().t < now - window_) samples_.pop_front();
}

void WindowMean::add(MonoTime t, const Vec2& v) {
  if (!samples_.empty() && t < samples_.back().t) samples_.clear();  // time went back
  samples_.push_back({t, v});
  expire(t);
}

std::optional<Vec2> WindowMean::mean(MonoTime now) const {
  if (samples_.empty()) return std::nullopt;
  if (window_ <= Nanos::zero()) return samples_.back().v;
  // Only the samples inside the window ending now count.
  Vec2 sum{0.0, 0.0};
  std::size_t n = 0;
  MonoTime first{}, last{};
  for (const auto& e : samples_) {
    if (e.t < now - window_) continue;
    if (n == 0) first = e.t;
    last = e.t;
    sum[0] += e.v[0];
    sum[1] += e.v[1];
    ++n;
  }
  if (n == 0 || 2 * (last - first) < window_) return std::nullopt;  // warming up
  return Vec2{sum[0] / static_cast<double>(n), sum[1] / static_cast<double>(n)};
}

void RateOverWindow::add(MonoTime t, const Vec2& v) {
  if (!history_.empty() && t < history_.back().t) history_.clear();
  history_.push_back({t, v});
  while (history_.size() > 1 && history_.front().t < t - span_) history_.pop_front();
}

std::optional<double> RateOverWindow::per_hour(MonoTime now) const {
  if (history_.size() < 2) return std::nullopt;
  const auto& a = history_.front();
  const auto& b = history_.back();
  if (b.t < now - span_) return std::nullopt;  // nothing recent
  const Nanos dt = b.t - a.t;
  if (dt <= Nanos::zero() || 2 * dt < span_) return std::nullopt;
  const double hours = std::chrono::duration<double, std::ratio<3600>>(dt).count();
  return std::hypot(b.v[0] - a.v[0], b.v[1] - a.v[1]) / hours;
}

}  // namespace plumb::alarms
