// SPDX-License-Identifier: Apache-2.0
// Drawing one Panel with PLplot: viewport, grid, axes with units (time axes with
// pltimefmt), bands, series, event markers, legend (plplot_backend.cpp calls it).
#include "plplot_draw.hpp"

#include <plplot.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "plumb/plot/text_chart.hpp"

namespace plumb::plot {

namespace {

// Colour map 0: 0 background, 1.. the Colour enum + 1, then the grid, then each Colour
// again with transparency for bands.
constexpr int kColours = 7;
constexpr int kGrid = kColours + 1;
constexpr int kBandBase = kColours + 2;
constexpr int kRgb[kColours][3] = {{0, 0, 0},      {31, 119, 180},  {214, 39, 40},  {44, 160, 44},
                                   {255, 127, 14}, {148, 103, 189}, {127, 127, 127}};

// Character heights (scale of PLplot's default): axis text, labels of points and markers,
// notes and legend.
constexpr double kText = 0.62;
constexpr double kSmall = 0.5;

int colour_index(Colour c) { return static_cast<int>(c) + 1; }
int band_index(Colour c) { return kBandBase + static_cast<int>(c); }

Colour marker_colour(MarkerKind k) {
  switch (k) {
    case MarkerKind::calibration:
      return Colour::purple;
    case MarkerKind::fault:
      return Colour::red;
    case MarkerKind::recovery:
      return Colour::green;
  }
  return Colour::grey;
}

// The glyph of a point symbol (drawn as text by plstring, the same in the legend).
const char* symbol_glyph(Symbol s) {
  switch (s) {
    case Symbol::circle:
      return "○";
    case Symbol::cross:
      return "×";
    case Symbol::plus:
      return "+";
    case Symbol::square:
      return "□";
    case Symbol::diamond:
      return "◇";
  }
  return "○";
}

// Consecutive finite (x, y) runs of a polyline: NaN breaks it.
template <class F>
void for_each_run(const std::vector<double>& x, const std::vector<double>& y, F draw) {
  std::vector<double> rx, ry;
  const std::size_t n = std::min(x.size(), y.size());
  for (std::size_t i = 0; i <= n; ++i) {
    if (i < n && std::isfinite(x[i]) && std::isfinite(y[i])) {
      rx.push_back(x[i]);
      ry.push_back(y[i]);
      continue;
    }
    if (!rx.empty()) draw(rx, ry);
    rx.clear();
    ry.clear();
  }
}

void draw_band(const Band& b) {
  std::vector<double> x, lo, hi;
  const std::size_t n = std::min({b.x.size(), b.lo.size(), b.hi.size()});
  auto flush = [&] {
    if (x.size() >= 2) {
      std::vector<double> px(x), py(hi);
      for (std::size_t k = x.size(); k-- > 0;) {
        px.push_back(x[k]);
        py.push_back(lo[k]);
      }
      plcol0(band_index(b.colour));
      plfill(static_cast<PLINT>(px.size()), px.data(), py.data());
    }
    x.clear();
    lo.clear();
    hi.clear();
  };
  for (std::size_t i = 0; i < n; ++i) {
    if (std::isfinite(b.x[i]) && std::isfinite(b.lo[i]) && std::isfinite(b.hi[i])) {
      x.push_back(b.x[i]);
      lo.push_back(b.lo[i]);
      hi.push_back(b.hi[i]);
    } else {
      flush();
    }
  }
  flush();
}

void draw_series(const Series& s, const Range& xr) {
  plcol0(colour_index(s.colour));
  if (s.style != SeriesStyle::points) {
    pllsty(s.style == SeriesStyle::dashed ? 3 : 1);
    plwidth(s.style == SeriesStyle::dashed ? 1.0 : 1.6);
    for_each_run(s.x, s.y, [](std::vector<double>& x, std::vector<double>& y) {
      plline(static_cast<PLINT>(x.size()), x.data(), y.data());
    });
    pllsty(1);
    plwidth(1.0);
  }
  if (s.style == SeriesStyle::points || s.style == SeriesStyle::line_points) {
    for_each_run(s.x, s.y, [&](std::vector<double>& x, std::vector<double>& y) {
      plstring(static_cast<PLINT>(x.size()), x.data(), y.data(), symbol_glyph(s.symbol));
    });
  }
  const std::size_t n = std::min({s.x.size(), s.y.size(), s.point_labels.size()});
  plschr(0.0, kSmall);
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i]) || s.point_labels[i].empty()) continue;
    plptex(s.x[i] + 0.012 * (xr.max - xr.min), s.y[i], 1.0, 0.0, 0.0,
           escape_text(s.point_labels[i]).c_str());
  }
  plschr(0.0, kText);
}

void draw_markers(const Panel& p, const Range& xr, const Range& yr) {
  const bool labels = p.markers.size() <= 12;
  for (const auto& m : p.markers) {
    if (!(m.x >= xr.min && m.x <= xr.max)) continue;
    plcol0(colour_index(marker_colour(m.kind)));
    pllsty(2);
    const double x[2] = {m.x, m.x}, y[2] = {yr.min, yr.max};
    plline(2, x, y);
    pllsty(1);
    if (labels && !m.label.empty()) {
      plschr(0.0, kSmall);
      plptex(m.x + 0.004 * (xr.max - xr.min), yr.max - 0.02 * (yr.max - yr.min), 0.0, -1.0, 0.0,
             escape_text(m.label).c_str());
      plschr(0.0, kText);
    }
  }
}

void draw_legend(const Panel& p) {
  std::vector<PLINT> opt, text_col, box_col, box_pat, line_col, line_sty, sym_col, sym_num;
  std::vector<PLFLT> box_scale, box_width, line_width, sym_scale;
  std::vector<std::string> text;
  std::vector<const char*> sym;
  auto add = [&](PLINT o, const std::string& name, int colour, PLINT style, const char* glyph) {
    opt.push_back(o);
    text.push_back(escape_text(name));
    text_col.push_back(1);
    box_col.push_back(colour);
    box_pat.push_back(0);
    box_scale.push_back(0.8);
    box_width.push_back(1.0);
    line_col.push_back(colour);
    line_sty.push_back(style);
    line_width.push_back(1.6);
    sym_col.push_back(colour);
    sym_scale.push_back(0.6);
    sym_num.push_back(1);
    sym.push_back(glyph);
  };
  for (const auto& b : p.bands)
    if (!b.name.empty()) add(PL_LEGEND_COLOR_BOX, b.name, band_index(b.colour), 1, "");
  for (const auto& s : p.series) {
    if (s.name.empty()) continue;
    PLINT o = 0;
    if (s.style != SeriesStyle::points) o |= PL_LEGEND_LINE;
    if (s.style == SeriesStyle::points || s.style == SeriesStyle::line_points)
      o |= PL_LEGEND_SYMBOL;
    add(o, s.name, colour_index(s.colour), s.style == SeriesStyle::dashed ? 3 : 1,
        symbol_glyph(s.symbol));
  }
  bool seen[3] = {false, false, false};
  for (const auto& m : p.markers) seen[static_cast<int>(m.kind)] = true;
  for (int k = 0; k < 3; ++k)
    if (seen[k])
      add(PL_LEGEND_LINE, to_string(static_cast<MarkerKind>(k)),
          colour_index(marker_colour(static_cast<MarkerKind>(k))), 2, "");
  if (opt.empty()) return;
  std::vector<const char*> text_ptr;
  text_ptr.reserve(text.size());
  for (const auto& t : text) text_ptr.push_back(t.c_str());
  PLFLT w = 0, h = 0;
  plschr(0.0, kSmall);
  pllegend(&w, &h, PL_LEGEND_BACKGROUND | PL_LEGEND_BOUNDING_BOX,
           PL_POSITION_TOP | PL_POSITION_RIGHT | PL_POSITION_INSIDE, 0.01, 0.01, 0.06, 0, 1, 1, 0,
           0, static_cast<PLINT>(opt.size()), opt.data(), 0.8, kSmall, 2.0, 0.0, text_col.data(),
           text_ptr.data(), box_col.data(), box_pat.data(), box_scale.data(), box_width.data(),
           line_col.data(), line_sty.data(), line_width.data(), sym_col.data(), sym_scale.data(),
           sym_num.data(), sym.data());
  plschr(0.0, kText);
}

// pltimefmt format for the span of a time axis (UTC).
const char* time_format(double span_s) {
  if (span_s <= 3600.0) return "%H:%M:%S";
  if (span_s <= 2 * 86400.0) return "%H:%M";
  if (span_s <= 60 * 86400.0) return "%m-%d";
  return "%Y-%m";
}

}  // namespace

std::string escape_text(const std::string& s) {
  std::string out;
  for (char c : s) {
    out += c;
    if (c == '#') out += '#';  // PLplot's escape character
  }
  return out;
}

void set_palette() {
  plscmap0n(kBandBase + kColours);
  plscol0(0, 255, 255, 255);
  for (int i = 0; i < kColours; ++i) {
    plscol0(i + 1, kRgb[i][0], kRgb[i][1], kRgb[i][2]);
    plscol0a(kBandBase + i, kRgb[i][0], kRgb[i][1], kRgb[i][2], 0.25);
  }
  plscol0(kGrid, 225, 225, 225);
}

void draw_panel(const Panel& p, double x0, double x1, double y0, double y1) {
  const Range xr = axis_range(p, true);
  const Range yr = axis_range(p, false);
  // Margins in page fractions: tick labels and axis titles left and below, the title and
  // the notes above.
  const double notes_h = 0.022 * static_cast<double>(p.notes.size());
  const double vx0 = x0 + 0.075, vx1 = x1 - 0.02, vy0 = y0 + 0.075, vy1 = y1 - 0.05 - notes_h;
  if (p.equal_scale) {
    plvpas(vx0, vx1, vy0, vy1, (yr.max - yr.min) / (xr.max - xr.min));
  } else {
    plvpor(vx0, vx1, vy0, vy1);
  }
  plwind(xr.min, xr.max, yr.min, yr.max);
  const bool time_x = p.x.scale == AxisScale::time_utc_s;
  if (time_x) pltimefmt(time_format(xr.max - xr.min));
  const char* xgrid = time_x ? "gd" : "g";
  plcol0(kGrid);
  plbox(xgrid, 0.0, 0, "g", 0.0, 0);
  for (const auto& b : p.bands) draw_band(b);
  for (const auto& s : p.series) draw_series(s, xr);
  draw_markers(p, xr, yr);
  plcol0(1);
  plbox(time_x ? "bcnstd" : "bcnst", 0.0, 0, "bcnstv", 0.0, 0);
  std::string xtitle = axis_title(p.x);
  if (time_x) xtitle += " (UTC) from " + format_utc_minutes(xr.min, false);
  plmtex("b", 3.2, 0.5, 0.5, escape_text(xtitle).c_str());
  plmtex("l", 5.5, 0.5, 0.5, escape_text(axis_title(p.y)).c_str());
  const double n = static_cast<double>(p.notes.size());
  plmtex("t", 1.0 + 1.6 * n, 0.5, 0.5, escape_text(p.title).c_str());
  plschr(0.0, kSmall);
  for (std::size_t k = 0; k < p.notes.size(); ++k)  // under the title, above the frame
    plmtex("t", 0.8 + 2.0 * (n - 1.0 - static_cast<double>(k)), 0.0, 0.0,
           escape_text(p.notes[k]).c_str());
  plschr(0.0, kText);
  draw_legend(p);
}

}  // namespace plumb::plot
