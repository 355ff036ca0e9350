// SPDX-License-Identifier: Apache-2.0
// Smoothing of alarm quantities over a time window (docs/alarms.md "Smoothing").
//
// Quantities are 2-vectors in the tower frame (axis tilts X_T, Y_T; displacements dx_T,
// dy_T; docs/conventions.md §5), smoothed per component before any magnitude is taken, so
// that wind sway (a sine about the lean) averages out instead of adding to the magnitude.
// Times are given explicitly (MonoTime, docs/conventions.md §1): no clock here.
#pragma once

#include <array>
#include <cstdint>
#include <deque>
#include <optional>

#include "plumb/time.hpp"

namespace plumb::alarms {

using Vec2 = std::array<double, 2>;

// Moving mean of the samples of the last `window`. A mean is given only once the samples
// span at least half the window (a warm-up after a start or a gap), and never from samples
// all older than the window. A zero window: the latest sample only.
class WindowMean {
 public:
  explicit WindowMean(Nanos window) : window_(window) {}
  void add(MonoTime t, const Vec2& v);
  [[nodiscard]] std::optional<Vec2> mean(MonoTime now) const;
  [[nodiscard]] std::size_t size() const noexcept { return samples_.size(); }
  void clear() noexcept { samples_.clear(); }

 private:
  struct Entry {
    MonoTime t;
    Vec2 v;
  };
  void expire(MonoTime now);
  Nanos window_;
  std::deque<Entry> samples_;
};

// The change of a smoothed 2-vector per hour over `span` (docs/alarms.md "rate"): the
// smoothed values are recorded as they come; the rate is |v(now) - v(oldest within the
// span)| divided by the time between them in hours, once that time is at least half the span.
class RateOverWindow {
 public:
  explicit RateOverWindow(Nanos span) : span_(span) {}
  void add(MonoTime t, const Vec2& v);
  [[nodiscard]] std::optional<double> per_hour(MonoTime now) const;
  void clear() noexcept { history_.clear(); }

 private:
  struct Entry {
    MonoTime t;
    Vec2 v;
  };
  Nanos span_;
  std::deque<Entry> history_;
};

}  // namespace plumb::alarms
