// SPDX-License-Identifier: Apache-2.0
// plumb::plot's axis ranges (figure.hpp): what both back-ends draw their axes with.
#include "plumb/plot/figure.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace {

using namespace plumb::plot;

Panel with_series(std::vector<double> x, std::vector<double> y) {
  Panel p;
  p.series.push_back({"s", std::move(x), std::move(y), SeriesStyle::line, Colour::blue, {}, {}});
  return p;
}

TEST(AxisRange, DataSpanPaddedFivePercentEachEnd) {
  const Panel p = with_series({0.0, 10.0}, {-0.05, 0.15});
  const Range x = axis_range(p, true);
  EXPECT_DOUBLE_EQ(x.min, -0.5);
  EXPECT_DOUBLE_EQ(x.max, 10.5);
  const Range y = axis_range(p, false);
  EXPECT_NEAR(y.min, -0.06, 1e-15);
  EXPECT_NEAR(y.max, 0.16, 1e-15);
}

TEST(AxisRange, BandsAndMarkersCountNaNDoesNot) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  Panel p = with_series({1.0, nan, 3.0}, {0.0, nan, 1.0});
  p.bands.push_back({"b", {1.0, 3.0}, {-1.0, nan}, {2.0, 0.5}, Colour::blue});
  p.markers.push_back({5.0, MarkerKind::fault, "faulted"});
  const Range x = axis_range(p, true);  // 1..5 from series and the marker
  EXPECT_DOUBLE_EQ(x.min, 1.0 - 0.2);
  EXPECT_DOUBLE_EQ(x.max, 5.0 + 0.2);
  const Range y = axis_range(p, false);  // -1..2 from the band
  EXPECT_DOUBLE_EQ(y.min, -1.15);
  EXPECT_DOUBLE_EQ(y.max, 2.15);
}

TEST(AxisRange, FixedEndsAndZero) {
  Panel p = with_series({2.0, 4.0}, {3.0, 5.0});
  p.y.min = 0.0;  // height from the base: never padded below 0
  EXPECT_DOUBLE_EQ(axis_range(p, false).min, 0.0);
  EXPECT_DOUBLE_EQ(axis_range(p, false).max, 5.0 + 0.1);
  p.x.include_zero = true;  // 0..4
  EXPECT_DOUBLE_EQ(axis_range(p, true).min, -0.2);
  EXPECT_DOUBLE_EQ(axis_range(p, true).max, 4.2);
}

TEST(AxisRange, SingleValueAndNoData) {
  const Panel one = with_series({7.0}, {1000.0});
  const Range y = axis_range(one, false);
  EXPECT_DOUBLE_EQ(y.min, 999.0);
  EXPECT_DOUBLE_EQ(y.max, 1001.0);
  const Panel zero = with_series({0.0}, {0.0});
  EXPECT_DOUBLE_EQ(axis_range(zero, false).min, -1e-9);
  EXPECT_DOUBLE_EQ(axis_range(zero, false).max, 1e-9);
  const Panel none;
  EXPECT_DOUBLE_EQ(axis_range(none, true).min, 0.0);
  EXPECT_DOUBLE_EQ(axis_range(none, true).max, 1.0);
}

TEST(AxisRange, EqualScaleGivesBothAxesTheLargerSpan) {
  Panel p = with_series({-1.0, 1.0}, {0.0, 10.0});
  p.equal_scale = true;
  const Range x = axis_range(p, true);
  const Range y = axis_range(p, false);
  EXPECT_DOUBLE_EQ(y.max - y.min, 11.0);  // 10 + 2 x 5 %
  EXPECT_DOUBLE_EQ(x.max - x.min, 11.0);
  EXPECT_DOUBLE_EQ(0.5 * (x.min + x.max), 0.0);  // about the data's centre
}

TEST(AxisTitle, UnitInBrackets) {
  EXPECT_EQ(axis_title({"x_T", "deg", AxisScale::linear, {}, {}, false}), "x_T [deg]");
  EXPECT_EQ(axis_title({"time", "", AxisScale::time_utc_s, {}, {}, false}), "time");
}

}  // namespace
