// SPDX-License-Identifier: Apache-2.0
// plumb::plot: the data model of plumbctl's figures (docs/plots.md), independent of how they
// are drawn. A Figure is a grid of Panels; a Panel has two Axes with units, Series (lines or
// points), Bands (a min/max envelope) and vertical Markers (events at an x). Two back-ends
// draw it: plplot_backend.hpp (PNG/SVG files) and text_chart.hpp (a terminal chart). Both
// take their axis ranges from axis_range(), so a file and a terminal show the same span.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace plumb::plot {

// How the values of an axis are read: plain numbers, or UTC times as seconds since the
// Unix epoch (the back-ends label them as UTC dates/times).
enum class AxisScale : std::uint8_t { linear, time_utc_s };

struct Axis {
  std::string label;  // the quantity, e.g. "x_T tilt"
  std::string unit;   // "deg", "mm", "m", ...; empty: none. Drawn as "label [unit]".
  AxisScale scale = AxisScale::linear;
  std::optional<double> min;  // fixed ends; otherwise from the data (axis_range)
  std::optional<double> max;
  bool include_zero = false;  // the range always contains 0 (displacement, residuals)
};

// The palette both back-ends know (PLplot colour map 0 entries; text charts ignore it).
enum class Colour : std::uint8_t { black, blue, red, green, orange, purple, grey };

enum class SeriesStyle : std::uint8_t {
  line,         // a polyline; NaN values break it (gaps in the data)
  points,       // one symbol per value
  line_points,  // both
  dashed,       // a dashed polyline (limits, reference lines)
};

// The symbol of a points series, in both back-ends.
enum class Symbol : std::uint8_t { circle, cross, plus, square, diamond };

struct Series {
  std::string name;  // legend entry
  std::vector<double> x;
  std::vector<double> y;
  SeriesStyle style = SeriesStyle::line;
  Colour colour = Colour::blue;
  Symbol symbol = Symbol::circle;
  std::vector<std::string> point_labels;  // empty, or one per point (drawn beside it)
};

// The envelope lo..hi over x (rollup min/max); NaN values break it.
struct Band {
  std::string name;
  std::vector<double> x;
  std::vector<double> lo;
  std::vector<double> hi;
  Colour colour = Colour::blue;
};

enum class MarkerKind : std::uint8_t { calibration, fault, recovery };
const char* to_string(MarkerKind k) noexcept;  // "calibration change", "sensor fault", ...
char marker_letter(MarkerKind k) noexcept;     // 'C', 'F', 'R' (text chart, legends)

// A vertical line at x across the panel (an event).
struct Marker {
  double x = 0.0;
  MarkerKind kind = MarkerKind::calibration;
  std::string label;  // short: "calib 3", "faulted"
};

struct Panel {
  std::string title;
  Axis x;
  Axis y;
  std::vector<Band> bands;
  std::vector<Series> series;
  std::vector<Marker> markers;
  bool equal_scale = false;        // one unit is as long on both axes (a plan view)
  std::vector<std::string> notes;  // lines printed under the panel's title (text) or inside
};

struct Figure {
  std::string title;
  std::vector<Panel> panels;
  int columns = 1;  // panels fill a grid of this many columns, row by row
  int width_px = 1000;
  int height_px = 700;
};

struct Range {
  double min = 0.0;
  double max = 1.0;
};

// The range an axis of a panel is drawn with: the fixed ends when given; otherwise the finite
// data (series, bands, and markers on x) with 5 % of the span added at each end (not past a
// fixed end), 0 included when asked. A single value v gets +/- max(|v| 1e-3, 1e-9) so that
// the range is never empty; no data gives 0..1. For an equal_scale panel both axes get the
// larger of the two spans, about their centres.
Range axis_range(const Panel& panel, bool x_axis);

// "label [unit]" (just the label when unit is empty).
std::string axis_title(const Axis& axis);

}  // namespace plumb::plot
