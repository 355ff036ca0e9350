// SPDX-License-Identifier: Apache-2.0
// What the terminal chart (text_chart.hpp, docs/plots.md "On a terminal") draws for the
// text chart tests, spelled once: a 40-column chart of 4 rows over 0.00..1.00 on both axes.
#pragma once

#include <array>
#include <string>

namespace plumb::plot::test {

// `s` `n` times.
inline std::string rep(const std::string& s, int n) {
  std::string out;
  for (int i = 0; i < n; ++i) out += s;
  return out;
}

// render_text(f, 40, 4) of one panel whose axes both run 0.00..1.00 (linear): `head` (the
// title and axis-name lines, each ending in a newline), the four rows' 34 plot columns
// after their margins (5 columns of "1.00"/"0.00" and a space, then the axis), the x axis,
// its end labels, and `legend` (its last line ends in a newline).
inline std::string unit_chart_40x4(const std::string& head, const std::array<std::string, 4>& rows,
                                   const std::string& legend) {
  return head + "1.00 \u2524" + rows[0] + "\n" + "     \u2502" + rows[1] + "\n" + "     \u2502" +
         rows[2] + "\n" + "0.00 \u2524" + rows[3] + "\n" + "     \u2514" + rep("\u2500", 34) +
         "\n" + "      0.00" + rep(" ", 26) + "1.00\n" + legend;
}

}  // namespace plumb::plot::test
