// SPDX-License-Identifier: Apache-2.0
// The terminal chart (text_chart.hpp) for known data, character for character.
#include "plumb/plot/text_chart.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <string>

#include "text_chart_expect.hpp"

namespace {

using namespace plumb::plot;

using plumb::plot::test::rep;
using plumb::plot::test::unit_chart_40x4;

// 40 columns: labels "1.00"/"0.00" (4) + a space = margin 5, the axis, 34 plot columns
// = 68 x 16 braille dots for 4 rows.
TEST(TextChart, PointsLandInTheirCells) {
  Figure f;
  Panel p;
  p.title = "pts panel";
  p.x = {"x", "m", AxisScale::linear, 0.0, 1.0, false};
  p.y = {"y", "m", AxisScale::linear, 0.0, 1.0, false};
  p.series.push_back({"pts",
                      {0.0, 1.0, 0.5},
                      {0.0, 1.0, 0.5},
                      SeriesStyle::points,
                      Colour::blue,
                      Symbol::circle,
                      {}});
  f.panels.push_back(p);
  // (0, 0): dot (0, 15) = cell (0, 3); (1, 1): dot (67, 0) = cell (33, 0); (0.5, 0.5): dot
  // (round(33.5) = 34, round(7.5) = 8) = cell (17, 2).
  const std::string expected = unit_chart_40x4(
      "pts panel\n  y: y [m], x: x [m]\n",
      {rep(" ", 33) + "o", rep(" ", 34), rep(" ", 17) + "o" + rep(" ", 16), "o" + rep(" ", 33)},
      "  o pts\n");
  EXPECT_EQ(render_text(f, 40, 4), expected);
  // Narrower than 40 columns is drawn at 40.
  EXPECT_EQ(render_text(f, 12, 4), expected);
}

TEST(TextChart, BrailleLineMarkersAndTimeAxis) {
  const double t0 = 1.8e9;  // 2027-01-15 08:00:00 UTC
  Figure f;
  f.title = "history";
  Panel p;
  p.x = {"time", "", AxisScale::time_utc_s, t0, t0 + 3600.0, false};
  p.y = {"level", "deg", AxisScale::linear, 0.0, 1.0, false};
  p.series.push_back(
      {"level", {t0, t0 + 3600.0}, {0.0, 0.0}, SeriesStyle::line, Colour::blue, {}, {}});
  p.markers.push_back({t0 + 1800.0, MarkerKind::fault, "faulted"});
  f.panels.push_back(p);
  // y = 0 is dot row 15 = the bottom dots (0x40, 0x80) of row 3: U+28C0 in every cell. The
  // marker at mid-span is dot column 34 = column 17.
  const std::string expected =
      "history\n\n"
      "  y: level [deg], x: time\n"
      "1.00 \u2524" +
      rep(" ", 34) + "\n" + "     \u2502" + rep(" ", 34) + "\n" + "     \u2502" + rep(" ", 34) +
      "\n" + "0.00 \u2524" + rep("\u28c0", 34) + "\n" + "     \u2514" + rep("\u2500", 34) + "\n" +
      "      " + rep(" ", 17) + "F" + rep(" ", 16) + "\n" + "      2027-01-15 08:00" + rep(" ", 9) +
      "09:00 UTC\n" + "  \u2824\u2824 level  F sensor fault\n";
  EXPECT_EQ(render_text(f, 40, 4), expected);
}

TEST(TextChart, DiagonalLineIsContinuous) {
  Figure f;
  Panel p;
  p.x = {"x", "", AxisScale::linear, 0.0, 1.0, false};
  p.y = {"y", "", AxisScale::linear, 0.0, 1.0, false};
  p.series.push_back({"", {0.0, 1.0}, {0.0, 1.0}, SeriesStyle::line, Colour::blue, {}, {}});
  f.panels.push_back(p);
  const std::string out = render_text(f, 40, 4);
  // 68 x 16 dots from the bottom left to the top right: every column of cells has dots, and
  // the first and last rows hold the ends.
  const auto first = out.find("1.00 \u2524");
  ASSERT_NE(first, std::string::npos);
  const std::string top_row = out.substr(first, out.find('\n', first) - first);
  // The last cell holds dots (66, 0) and (67, 0): bits 0x01 | 0x08.
  EXPECT_EQ(top_row.substr(top_row.size() - 3), "\u2809");
  const auto last = out.find("0.00 \u2524");
  ASSERT_NE(last, std::string::npos);
  // The first cell holds dots (0, 15) and (1, 15): bits 0x40 | 0x80.
  EXPECT_EQ(out.substr(last + std::string("0.00 \u2524").size(), 3), "\u28c0");
}

TEST(TerminalColumns, IoctlElseColumnsElse80) {
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);  // not a terminal: TIOCGWINSZ fails
  const char* saved = std::getenv("COLUMNS");
  const std::string keep = saved != nullptr ? saved : "";
  setenv("COLUMNS", "123", 1);
  EXPECT_EQ(terminal_columns(fds[1]), 123);
  setenv("COLUMNS", "abc", 1);
  EXPECT_EQ(terminal_columns(fds[1]), 80);
  unsetenv("COLUMNS");
  EXPECT_EQ(terminal_columns(fds[1]), 80);
  if (saved != nullptr) setenv("COLUMNS", keep.c_str(), 1);
  close(fds[0]);
  close(fds[1]);
}

TEST(TextChart, UtcMinutes) {
  EXPECT_EQ(format_utc_minutes(1.8e9, false), "2027-01-15 08:00");
  EXPECT_EQ(format_utc_minutes(1.8e9 + 59.9, true), "08:00");
}

}  // namespace
