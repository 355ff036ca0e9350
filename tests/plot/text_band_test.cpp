// SPDX-License-Identifier: Apache-2.0
// Issue 13: the terminal chart draws a panel's bands (the rollups' min..max) as shaded cells
// (U+2591) behind the series, with a legend entry (text_chart.hpp, docs/plots.md "On a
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

const std::string kShade = "\u2591";

Panel unit_panel() {
  Panel p;
  p.title = "band";
  p.x = {"x", "s", AxisScale::linear, 0.0, 1.0, false};
  p.y = {"y", "deg", AxisScale::linear, 0.0, 1.0, false};
  return p;
}

// 40 columns: margin 5 ("1.00" and a space), the axis, 34 columns = 68 x 16 dots in 4 rows.
// The band 0..1 over the whole span covers every cell. The mean at 0.5 is dot row
// round(7.5) = 8, the top dots of text row 2 in both columns of each cell: 0x01 | 0x08 =
// U+2809, drawn over the shade; every other cell is shaded.
TEST(TextChartBand, ShadedBehindTheSeriesWithALegendEntry) {
  Figure f;
  Panel p = unit_panel();
  p.bands.push_back({"min..max", {0.0, 1.0}, {0.0, 0.0}, {1.0, 1.0}, Colour::blue});
  p.series.push_back({"mean", {0.0, 1.0}, {0.5, 0.5}, SeriesStyle::line, Colour::blue, {}, {}});
  f.panels.push_back(p);
  const std::string expected =
      unit_chart_40x4("band\n  y: y [deg], x: x [s]\n",
                      {rep(kShade, 34), rep(kShade, 34), rep("\u2809", 34), rep(kShade, 34)},
                      "  " + kShade + kShade + " min..max  \u2824\u2824 mean\n");
  EXPECT_EQ(render_text(f, 40, 4), expected);
}

// A band narrower than the chart shades only the rows it reaches: 0.25..0.75 is dot rows
// round(0.25 x 15) = 4 (text row 1) to round(0.75 x 15) = 11 (text row 2). Between two points
// it is interpolated dot column by dot column: from 0.25..0.75 at x = 0 to 0..1 at x = 1.
TEST(TextChartBand, ShadesOnlyTheRowsItReachesInterpolatedBetweenPoints) {
  Figure f;
  Panel p = unit_panel();
  p.bands.push_back({"", {0.0, 1.0}, {0.25, 0.25}, {0.75, 0.75}, Colour::blue});
  f.panels.push_back(p);
  EXPECT_EQ(render_text(f, 40, 4),
            unit_chart_40x4("band\n  y: y [deg], x: x [s]\n",
                            {rep(" ", 34), rep(kShade, 34), rep(kShade, 34), rep(" ", 34)}, ""));
  f.panels[0].bands[0] = {"", {0.0, 1.0}, {0.25, 0.0}, {0.75, 1.0}, Colour::blue};
  const std::string out = render_text(f, 40, 4);
  std::string top = out.substr(out.find("1.00 \u2524") + std::string("1.00 \u2524").size());
  top = top.substr(0, top.find('\n'));
  std::string bottom = out.substr(out.find("0.00 \u2524") + std::string("0.00 \u2524").size());
  bottom = bottom.substr(0, bottom.find('\n'));
  // hi(x) = 0.75 + 0.25 x reaches dot row 3 (y >= 0.7667) from x = 0.0667 (dot column 4.5);
  // lo(x) = 0.25 - 0.25 x reaches dot row 12 (y <= 0.2333) from the same x.
  EXPECT_EQ(top, rep(" ", 2) + rep(kShade, 32)) << out;
  EXPECT_EQ(bottom, rep(" ", 2) + rep(kShade, 32)) << out;
}

// A NaN breaks a band as it breaks a line: its two ends have no finite neighbour and shade
// their own columns only, dot column 0 (cell 0) and 67 (cell 33).
TEST(TextChartBand, NanBreaksABand) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  Figure f;
  Panel p = unit_panel();
  p.bands.push_back({"min..max", {0.0, 0.5, 1.0}, {0.0, nan, 0.0}, {1.0, 1.0, 1.0}, Colour::blue});
  f.panels.push_back(p);
  const std::string edge = kShade + rep(" ", 32) + kShade;
  const std::string expected =
      unit_chart_40x4("band\n  y: y [deg], x: x [s]\n", {edge, edge, edge, edge},
                      "  " + kShade + kShade + " min..max\n");
  EXPECT_EQ(render_text(f, 40, 4), expected);
}

// Without fixed ends the band's min and max set the y range (axis_range), so the band
// reaches the chart's top and bottom rows.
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
  EXPECT_NE(out.find(" 1.10 \u2524" + kShade), std::string::npos) << out;
  EXPECT_NE(out.find("-1.10 \u2524" + kShade), std::string::npos) << out;
  EXPECT_EQ(out.find("  " + kShade + kShade + " "), std::string::npos)
      << "an unnamed band has no legend entry\n"
      << out;
}

}  // namespace
