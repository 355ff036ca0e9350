// SPDX-License-Identifier: Apache-2.0
// Smoothing of alarm quantities over a time window (docs/alarms.md "Smoothing").
//
// Quantities are 2-vectors in the tower frame (axis tilts X_T, Y_T; displacements dx_T,
// dy_T; docs/conventions.md §5), smoothed per component before any magnitude is taken, so
// that wind sway (a sine about the lean) averages out instead of adding to the magnitude.
// Times are explicit monotonic nanoseconds: no clock here.
#pragma once

#include <array>
#include <cstdint>
#include <deque>
#include <optional>

namespace plumb::alarms {

using Vec2 = std::array<double, 2>;

// Moving mean of the samples of the last window_ns. A mean is given only once the samples
// span at least half the window (a warm-up after a start or a gap), and never from samples
// all older than the window. window_ns == 0: the latest sample only.
class WindowMean {
 public:
  explicit WindowMean(std::int64_t window_ns) : window_ns_(window_ns) {}
  void add(std::int64_t t_ns, const Vec2& v);
  [[nodiscard]] std::optional<Vec2> mean(std::int64_t now_ns) const;
  [[nodiscard]] std::size_t size() const noexcept { return samples_.size(); }
  void clear() noexcept { samples_.clear(); }

 private:
  struct Entry {
    std::int64_t t_ns;
    Vec2 v;
  };
  void expire(std::int64_t now_ns);
  std::int64_t window_ns_;
  std::deque<Entry> samples_;
};

// The change of a smoothed 2-vector per hour over span_ns (docs/alarms.md "rate"): the
// smoothed values are recorded as they come; the rate is |v(now) - v(oldest within the
// span)| divided by the time between them in hours, once that time is at least half the span.
class RateOverWindow {
 public:
  explicit RateOverWindow(std::int64_t span_ns) : span_ns_(span_ns) {}
  void add(std::int64_t t_ns, const Vec2& v);
  [[nodiscard]] std::optional<double> per_hour(std::int64_t now_ns) const;
  void clear() noexcept { history_.clear(); }

 private:
  struct Entry {
    std::int64_t t_ns;
    Vec2 v;
  };
  std::int64_t span_ns_;
  std::deque<Entry> history_;
};

}  // namespace plumb::alarms
