// SPDX-License-Identifier: Apache-2.0
// The terminal chart of a Figure: braille lines, ASCII point symbols (text_chart.hpp).
#include "plumb/plot/text_chart.hpp"

#include <fmt/format.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <utility>
#include <vector>

#include "plumb/time_text.hpp"

namespace plumb::plot {
namespace {

constexpr int kMinWidth = 40;
constexpr int kMinRows = 4;

// Bits of the 8 dots of a braille cell (U+2800 + bits), by [column][row] within the cell.
constexpr unsigned kBrailleBit[2][4] = {{0x01, 0x02, 0x04, 0x40}, {0x08, 0x10, 0x20, 0x80}};

char symbol_char(Symbol s) {
  switch (s) {
    case Symbol::circle:
      return 'o';
    case Symbol::cross:
      return 'x';
    case Symbol::plus:
      return '+';
    case Symbol::square:
      return '#';
    case Symbol::diamond:
      return '*';
  }
  return 'o';
}

std::string braille(unsigned bits) {
  const unsigned cp = 0x2800 + bits;  // 3 bytes of UTF-8: E2 A0..A3 80..BF
  std::string s;
  s += static_cast<char>(0xE0 | (cp >> 12));
  s += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
  s += static_cast<char>(0x80 | (cp & 0x3F));
  return s;
}

// Decimals for values on an axis of this span: three significant digits of the span.
int decimals_for(double span) {
  if (!(span > 0)) return 3;
  return std::clamp(static_cast<int>(std::ceil(-std::log10(span))) + 2, 0, 6);
}

// UTC as [YYYY-MM-DD ]HH:MM[:SS], cut from plumb's one table formatter (plumb/time_text.hpp:
// "2026-12-17 21:40:00Z"), t_s rounded down to its second.
std::string utc(double t_s, bool date, bool seconds) {
  const std::string full = plumb::format_table_utc(static_cast<std::int64_t>(std::floor(t_s)) *
                                                   static_cast<std::int64_t>(1'000'000'000));
  const std::size_t len = seconds ? 8 : 5;  // "HH:MM:SS" or "HH:MM" after "YYYY-MM-DD "
  return date ? full.substr(0, 11 + len) : full.substr(11, len);
}

std::string value_label(const Axis& a, double v, const Range& r, bool right_end) {
  if (a.scale == AxisScale::time_utc_s) {
    const bool same_day = std::floor(r.min / 86400.0) == std::floor(r.max / 86400.0) && right_end;
    // Seconds when the span is under 10 minutes (minutes alone would repeat).
    const bool seconds = r.max - r.min < 600.0;
    return utc(v, !same_day, seconds) + (right_end ? " UTC" : "");
  }
  return fmt::format("{:.{}f}", v, decimals_for(r.max - r.min));
}

// How a polyline is dotted: every dot, or two on two off (dashed series: limits, references).
enum class Pattern : std::uint8_t { solid, dashed };

// The light shade (U+2591) of a cell inside a band with nothing drawn on it.
constexpr const char* kShade = "\u2591";

// A grid of cells, each braille dots, one symbol character, a band's shade or blank (in that
// order of precedence: the series are drawn over the bands).
class Canvas {
 public:
  Canvas(int cols, int rows)
      : cols_(cols),
        rows_(rows),
        bits_(static_cast<std::size_t>(cols * rows), 0u),
        symbol_(static_cast<std::size_t>(cols * rows), '\0'),
        shaded_(static_cast<std::size_t>(cols * rows), false) {}
  [[nodiscard]] int dot_cols() const { return cols_ * 2; }
  [[nodiscard]] int dot_rows() const { return rows_ * 4; }
  void dot(int dx, int dy) {
    if (dx < 0 || dy < 0 || dx >= dot_cols() || dy >= dot_rows()) return;
    bits_[index(dx / 2, dy / 4)] |= kBrailleBit[dx % 2][dy % 4];
  }
  void line(int x0, int y0, int x1, int y1, Pattern pattern) {
    // Bresenham, the dots kept as the pattern says.
    const int dx = std::abs(x1 - x0), dy = -std::abs(y1 - y0);
    const int sx = x0 < x1 ? 1 : -1, sy = y0 < y1 ? 1 : -1;
    int err = dx + dy, step = 0;
    for (;;) {
      const bool on = pattern == Pattern::solid || step % 4 < 2;
      if (on) dot(x0, y0);
      ++step;
      if (x0 == x1 && y0 == y1) break;
      const int e2 = 2 * err;
      if (e2 >= dy) {
        err += dy;
        x0 += sx;
      }
      if (e2 <= dx) {
        err += dx;
        y0 += sy;
      }
    }
  }
  // Shades the cells of dot column dx from dot row `top` down to `bottom` (either may lie
  // beyond the grid: the part inside is shaded).
  void shade(int dx, int top, int bottom) {
    if (top > bottom) std::swap(top, bottom);
    if (dx < 0 || dx >= dot_cols() || bottom < 0 || top >= dot_rows()) return;
    top = std::max(top, 0);
    bottom = std::min(bottom, dot_rows() - 1);
    for (int r = top / 4; r <= bottom / 4; ++r) shaded_[index(dx / 2, r)] = true;
  }
  void symbol(int dx, int dy, char c) {
    if (dx < 0 || dy < 0 || dx >= dot_cols() || dy >= dot_rows()) return;
    symbol_[index(dx / 2, dy / 4)] = c;
  }
  [[nodiscard]] std::string row(int r) const {
    std::string s;
    for (int c = 0; c < cols_; ++c) {
      const std::size_t i = index(c, r);
      if (symbol_[i] != '\0') {
        s += symbol_[i];
      } else if (bits_[i] != 0) {
        s += braille(bits_[i]);
      } else if (shaded_[i]) {
        s += kShade;
      } else {
        s += ' ';
      }
    }
    return s;
  }

 private:
  [[nodiscard]] std::size_t index(int c, int r) const {
    return static_cast<std::size_t>(r) * static_cast<std::size_t>(cols_) +
           static_cast<std::size_t>(c);
  }
  int cols_, rows_;
  std::vector<unsigned> bits_;
  std::vector<char> symbol_;
  std::vector<bool> shaded_;
};

// Position of v in [0, n - 1] dots along a range (rounded); `flip` for y (top row 0).
int to_dot(double v, const Range& r, int n, bool flip) {
  const double f = (v - r.min) / (r.max - r.min);
  const double d = std::round((flip ? 1.0 - f : f) * (n - 1));
  return static_cast<int>(std::clamp(d, -1.0, static_cast<double>(n)));
}

// The polyline through (x[i], y[i]); a non-finite value breaks it. A point with no finite
// neighbour is one dot.
void polyline(Canvas& cv, const std::vector<double>& x, const std::vector<double>& y,
              const Range& xr, const Range& yr, Pattern pattern) {
  const std::size_t n = std::min(x.size(), y.size());
  bool have_prev = false;
  int px = 0, py = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(x[i]) || !std::isfinite(y[i])) {
      have_prev = false;
      continue;
    }
    const int dx = to_dot(x[i], xr, cv.dot_cols(), false);
    const int dy = to_dot(y[i], yr, cv.dot_rows(), true);
    if (have_prev) {
      cv.line(px, py, dx, dy, pattern);
    } else {
      cv.dot(dx, dy);
    }
    px = dx;
    py = dy;
    have_prev = true;
  }
}

// A band: in every dot column between two consecutive finite points (x, lo, hi), the cells
// from the interpolated hi down to the interpolated lo are shaded; a non-finite value breaks
// it, and a point with no finite neighbour shades its own column.
void band_fill(Canvas& cv, const Band& b, const Range& xr, const Range& yr) {
  const std::size_t n = std::min({b.x.size(), b.lo.size(), b.hi.size()});
  auto row_of = [&](double v) { return to_dot(v, yr, cv.dot_rows(), true); };
  bool have_prev = false;
  int px = 0;
  double plo = 0.0, phi = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(b.x[i]) || !std::isfinite(b.lo[i]) || !std::isfinite(b.hi[i])) {
      have_prev = false;
      continue;
    }
    const int dx = to_dot(b.x[i], xr, cv.dot_cols(), false);
    if (!have_prev || dx == px) {
      cv.shade(dx, row_of(b.hi[i]), row_of(b.lo[i]));
    } else {
      const int step = dx > px ? 1 : -1;
      for (int d = px; d != dx + step; d += step) {
        const double f = static_cast<double>(d - px) / static_cast<double>(dx - px);
        cv.shade(d, row_of(phi + f * (b.hi[i] - phi)), row_of(plo + f * (b.lo[i] - plo)));
      }
    }
    px = dx;
    plo = b.lo[i];
    phi = b.hi[i];
    have_prev = true;
  }
}

// A band's legend glyph: two shaded cells.
std::string band_glyph() { return std::string(kShade) + kShade; }  // ░░

std::string legend_glyph(const Series& s) {
  if (s.style == SeriesStyle::points) return std::string(1, symbol_char(s.symbol));
  if (s.style == SeriesStyle::dashed) return braille(0x09) + braille(0x00);  // ⠉⠀
  return braille(0x24) + braille(0x24);                                      // ⠤⠤
}

// Columns of UTF-8 text: one per code point (braille, box drawing and ASCII are one wide).
int columns_of(const std::string& s) {
  int n = 0;
  for (unsigned char c : s) n += (c & 0xC0) != 0x80;
  return n;
}

// Text wrapped at spaces to lines of at most `width` columns (a longer word stays whole);
// the text's leading spaces start the first line, `indent` the others.
std::string wrap(const std::string& text, int width, const std::string& indent) {
  const std::size_t lead = std::min(text.find_first_not_of(' '), text.size());
  std::string out, line = text.substr(0, lead);
  bool at_start = true;
  for (std::size_t pos = lead; pos < text.size();) {
    std::size_t end = text.find(' ', pos);
    if (end == std::string::npos) end = text.size();
    const std::string word = text.substr(pos, end - pos);
    pos = end + 1;
    if (word.empty()) continue;
    if (!at_start && columns_of(line) + 1 + columns_of(word) > width) {
      out += line + "\n";
      line = indent;
      at_start = true;
    }
    if (!at_start) line += ' ';
    line += word;
    at_start = false;
  }
  return out + line + "\n";
}

void render_panel(const Panel& p, int width, int rows, std::string& out) {
  const Range xr = axis_range(p, true);
  const Range yr = axis_range(p, false);
  const std::string ytop = value_label(p.y, yr.max, yr, false);
  const std::string ybot = value_label(p.y, yr.min, yr, false);
  const int margin = static_cast<int>(std::max(ytop.size(), ybot.size())) + 1;
  int cols = std::max(10, width - margin - 1);
  if (p.equal_scale) {
    // Braille dots are about square on a terminal (a cell is twice as tall as wide and has
    // 2 x 4 dots): a square plot is 2 * rows columns wide.
    rows *= 2;
    cols = std::min(cols, 2 * rows);
  }
  Canvas cv(cols, rows);
  // Bands shade their cells; the series are drawn over them (docs/plots.md "On a terminal").
  for (const auto& b : p.bands) band_fill(cv, b, xr, yr);
  for (const auto& s : p.series) {
    const std::size_t n = std::min(s.x.size(), s.y.size());
    const bool lines = s.style != SeriesStyle::points;
    const bool marks = s.style == SeriesStyle::points || s.style == SeriesStyle::line_points;
    if (lines)
      polyline(cv, s.x, s.y, xr, yr,
               s.style == SeriesStyle::dashed ? Pattern::dashed : Pattern::solid);
    if (!marks) continue;
    for (std::size_t i = 0; i < n; ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      cv.symbol(to_dot(s.x[i], xr, cv.dot_cols(), false), to_dot(s.y[i], yr, cv.dot_rows(), true),
                symbol_char(s.symbol));
    }
  }

  if (!p.title.empty()) out += wrap(p.title, width, "  ");
  out += wrap(fmt::format("  y: {}, x: {}", axis_title(p.y), axis_title(p.x)), width, "    ");
  for (const auto& n : p.notes) out += wrap("  " + n, width, "    ");
  for (int r = 0; r < rows; ++r) {
    const std::string label = r == 0 ? ytop : r == rows - 1 ? ybot : std::string();
    out += fmt::format("{:>{}} {}{}\n", label, margin - 1,
                       r == 0 || r == rows - 1 ? "\u2524" : "\u2502", cv.row(r));
  }
  out += std::string(static_cast<std::size_t>(margin), ' ') + "\u2514";
  for (int c = 0; c < cols; ++c) out += "\u2500";
  out += "\n";
  if (!p.markers.empty()) {
    std::string row(static_cast<std::size_t>(cols), ' ');
    for (const auto& m : p.markers) {
      const int d = to_dot(m.x, xr, cols * 2, false);
      if (d >= 0 && d < cols * 2) row[static_cast<std::size_t>(d / 2)] = marker_letter(m.kind);
    }
    out += std::string(static_cast<std::size_t>(margin + 1), ' ') + row + "\n";
  }
  const std::string xl = value_label(p.x, xr.min, xr, false);
  const std::string xh = value_label(p.x, xr.max, xr, true);
  const int gap = std::max(1, cols - static_cast<int>(xl.size() + xh.size()));
  out += std::string(static_cast<std::size_t>(margin + 1), ' ') + xl +
         std::string(static_cast<std::size_t>(gap), ' ') + xh + "\n";
  std::vector<std::string> entries;
  for (const auto& b : p.bands)
    if (!b.name.empty()) entries.push_back("  " + band_glyph() + " " + b.name);
  for (const auto& s : p.series)
    if (!s.name.empty()) entries.push_back("  " + legend_glyph(s) + " " + s.name);
  bool kind_seen[3] = {false, false, false};
  for (const auto& m : p.markers) kind_seen[static_cast<int>(m.kind)] = true;
  for (int k = 0; k < 3; ++k)
    if (kind_seen[k])
      entries.push_back(fmt::format("  {} {}", marker_letter(static_cast<MarkerKind>(k)),
                                    to_string(static_cast<MarkerKind>(k))));
  std::string legend;  // entries on lines of at most `width` columns
  for (const auto& e : entries) {
    if (!legend.empty() && columns_of(legend) + columns_of(e) > width) {
      out += legend + "\n";
      legend.clear();
    }
    legend += e;
  }
  if (!legend.empty()) out += legend + "\n";
}

}  // namespace

std::string format_utc_minutes(double t_s, bool short_form) { return utc(t_s, !short_form, false); }

std::string render_text(const Figure& figure, int width, int rows) {
  width = std::max(width, kMinWidth);
  rows = std::max(rows, kMinRows);
  std::string out;
  if (!figure.title.empty()) out += wrap(figure.title, width, "  ");
  for (std::size_t i = 0; i < figure.panels.size(); ++i) {
    if (i > 0 || !figure.title.empty()) out += "\n";
    render_panel(figure.panels[i], width, rows, out);
  }
  return out;
}

int terminal_columns(int fd) {
  winsize ws{};
  if (::ioctl(fd, TIOCGWINSZ, &ws) == 0 && ws.ws_col > 0) return ws.ws_col;
  if (const char* c = std::getenv("COLUMNS"); c != nullptr) {
    char* end = nullptr;
    const long v = std::strtol(c, &end, 10);
    if (end != c && *end == '\0' && v > 0 && v < 10000) return static_cast<int>(v);
  }
  return 80;
}

}  // namespace plumb::plot
