// SPDX-License-Identifier: Apache-2.0
// Axis ranges and titles of the plot data model (figure.hpp, docs/plots.md "Axes").
#include "plumb/plot/figure.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "plumb/enum_names.hpp"

namespace plumb::plot {
namespace {

constexpr double kPadFraction = 0.05;  // of the data span, at each end (figure.hpp)

struct Extent {
  double lo = std::numeric_limits<double>::infinity();
  double hi = -std::numeric_limits<double>::infinity();
  void add(double v) {
    if (!std::isfinite(v)) return;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  [[nodiscard]] bool empty() const { return lo > hi; }
};

Extent data_extent(const Panel& p, bool x_axis) {
  Extent e;
  for (const auto& s : p.series)
    for (double v : x_axis ? s.x : s.y) e.add(v);
  for (const auto& b : p.bands) {
    if (x_axis) {
      for (double v : b.x) e.add(v);
    } else {
      for (double v : b.lo) e.add(v);
      for (double v : b.hi) e.add(v);
    }
  }
  if (x_axis)
    for (const auto& m : p.markers) e.add(m.x);
  return e;
}

Range padded(const Axis& a, Extent e) {
  if (a.include_zero) e.add(0.0);
  if (e.empty()) return {a.min.value_or(0.0), a.max.value_or(1.0)};
  double lo = e.lo, hi = e.hi;
  if (hi - lo <= 0.0) {
    const double w = std::max(std::fabs(lo) * 1e-3, 1e-9);
    lo -= w;
    hi += w;
  } else {
    const double pad = (hi - lo) * kPadFraction;
    lo -= pad;
    hi += pad;
  }
  if (a.min) lo = *a.min;
  if (a.max) hi = *a.max;
  if (!(hi > lo)) hi = lo + 1.0;
  return {lo, hi};
}

}  // namespace

constexpr EnumName<MarkerKind> kMarkerKindNames[] = {
    {MarkerKind::calibration, "calibration change"},
    {MarkerKind::fault, "sensor fault"},
    {MarkerKind::recovery, "sensor recovered"},
};

const char* to_string(MarkerKind k) noexcept { return name_of(kMarkerKindNames, k, "event"); }

// One letter a kind, as a string (the name tables hold text): its first character.
constexpr EnumName<MarkerKind> kMarkerKindLetters[] = {
    {MarkerKind::calibration, "C"},
    {MarkerKind::fault, "F"},
    {MarkerKind::recovery, "R"},
};

char marker_letter(MarkerKind k) noexcept { return name_of(kMarkerKindLetters, k, "?")[0]; }

Range axis_range(const Panel& panel, bool x_axis) {
  const Axis& a = x_axis ? panel.x : panel.y;
  Range r = padded(a, data_extent(panel, x_axis));
  if (!panel.equal_scale || a.min || a.max) return r;
  const Axis& o = x_axis ? panel.y : panel.x;
  const Range other = padded(o, data_extent(panel, !x_axis));
  const double span = std::max(r.max - r.min, other.max - other.min);
  const double mid = 0.5 * (r.min + r.max);
  return {mid - 0.5 * span, mid + 0.5 * span};
}

std::string axis_title(const Axis& axis) {
  return axis.unit.empty() ? axis.label : axis.label + " [" + axis.unit + "]";
}

}  // namespace plumb::plot
