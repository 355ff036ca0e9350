// SPDX-License-Identifier: Apache-2.0
// Issue 13: the terminal chart draws a panel's bands (the rollups' min..max) as their two
// edges, dotted, under the series, with a legend entry (text_chart.hpp, docs/plots.md "On a
// terminal"), character for character.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "plumb/plot/text_chart.hpp"
#include "text_chart_expect.hpp"

namespace {

using namespace plumb::plot;

using plumb::plot::test::rep;
using plumb::plot::test::unit_chart_40x4;

Panel unit_panel() {
  Panel p;
  p.title = "band";
  p.x = {"x", "s", AxisScale::linear, 0.0, 1.0, false};
  p.y = {"y", "deg", AxisScale::linear, 0.0, 1.0, false};
  return p;
}

// 40 columns: margin 5 ("1.00" and a space), the axis, 34 columns = 68 x 16 dots in 4 rows.
// The band 0..1 over the whole span: its max on dot row 0, its min on dot row 15, each a dot
// in every other dot column (0, 2, .., 66), the left column of every cell: bit 0x01 (top row
// of a cell) = U+2801, bit 0x40 (bottom row) = U+2840. The mean at 0.5 is dot row
// round(7.5) = 8, the top dots of text row 2 in both columns: 0x01 | 0x08 = U+2809.
TEST(TextChartBand, EdgesDottedUnderTheSeriesWithALegendEntry) {
  Figure f;
  Panel p = unit_panel();
  p.bands.push_back({"min..max", {0.0, 1.0}, {0.0, 0.0}, {1.0, 1.0}, Colour::blue});
  p.series.push_back({"mean", {0.0, 1.0}, {0.5, 0.5}, SeriesStyle::line, Colour::blue, {}, {}});
  f.panels.push_back(p);
  const std::string expected =
      unit_chart_40x4("band\n  y: y [deg], x: x [s]\n",
                      {rep("\u2801", 34), rep(" ", 34), rep("\u2809", 34), rep("\u2840", 34)},
                      "  \u28c9\u28c9 min..max  \u2824\u2824 mean\n");
  EXPECT_EQ(render_text(f, 40, 4), expected);
}

// A NaN breaks an edge as it breaks a line: the min's two ends are lone dots, (0, 15) in the
// first cell (0x40) and (67, 15) in the last (its right column: 0x80); the max, unbroken,
// is dotted across (0.5 is dot column 34, even, so the dots stay on the even columns).
TEST(TextChartBand, NanBreaksAnEdge) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  Figure f;
  Panel p = unit_panel();
  p.bands.push_back({"min..max", {0.0, 0.5, 1.0}, {0.0, nan, 0.0}, {1.0, 1.0, 1.0}, Colour::blue});
  f.panels.push_back(p);
  const std::string expected = unit_chart_40x4(
      "band\n  y: y [deg], x: x [s]\n",
      {rep("\u2801", 34), rep(" ", 34), rep(" ", 34), "\u2840" + rep(" ", 32) + "\u2880"},
      "  \u28c9\u28c9 min..max\n");
  EXPECT_EQ(render_text(f, 40, 4), expected);
}

// Without fixed ends the band's min and max set the y range (axis_range), so the edges are
// the chart's top and bottom rows.
TEST(TextChartBand, BandWidensTheRangeToItsEdges) {
  Figure f;
  Panel p;
  p.x = {"x", "", AxisScale::linear, 0.0, 1.0, false};
  p.y = {"y", "", AxisScale::linear, {}, {}, false};
  p.bands.push_back({"", {0.0, 1.0}, {-1.0, -1.0}, {1.0, 1.0}, Colour::blue});
  p.series.push_back({"", {0.0, 1.0}, {0.0, 0.0}, SeriesStyle::line, Colour::blue, {}, {}});
  f.panels.push_back(p);
  const std::string out = render_text(f, 40, 4);
  // The range is -1.1..1.1 (5 % of the span each end): labels "1.10" and "-1.10".
  EXPECT_NE(out.find(" 1.10 \u2524"), std::string::npos) << out;
  EXPECT_NE(out.find("-1.10 \u2524"), std::string::npos) << out;
  EXPECT_EQ(out.find("\u28c9"), std::string::npos) << "an unnamed band has no legend entry\n"
                                                   << out;
}

}  // namespace
