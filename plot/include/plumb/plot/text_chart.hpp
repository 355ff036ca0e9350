// SPDX-License-Identifier: Apache-2.0
// A compact terminal chart of a Figure (docs/plots.md "On a terminal"): what `plumbctl plot`
// prints without -o, so that an SSH session shows the shape at once.
//
// Each panel, one under the other: its title, "y: ..., x: ..." with units, a grid of
// `rows` text rows whose cells are Unicode braille characters (2 x 4 dots a cell) for line
// series and an ASCII symbol per point for point series (o x + # *, figure.hpp Symbol), the
// y range's ends written at the left, an axis line, a row with the letter of each marker
// (C calibration, F fault, R recovery) under its time, the x range's ends, and a legend.
// A band (the rollups' min..max) shades the cells it covers with U+2591 (light shade) behind
// the series, which are drawn over it, with "░░ name" in the legend. The ranges are
// axis_range()'s, the same as a PNG/SVG of the figure shows.
#pragma once

#include <string>

#include "plumb/plot/figure.hpp"

namespace plumb::plot {

// The chart, `width` columns wide (at least 40; narrower is widened), `rows` text rows of
// plot per panel (at least 4). Lines end in '\n'; UTF-8.
std::string render_text(const Figure& figure, int width, int rows = 8);

// The width of the terminal on fd (ioctl TIOCGWINSZ), else $COLUMNS when it is a positive
// number, else 80.
int terminal_columns(int fd);

// "2026-12-23 10:05" (UTC) for t seconds since the epoch; "10:05" when short is set.
std::string format_utc_minutes(double t_s, bool short_form);

}  // namespace plumb::plot
