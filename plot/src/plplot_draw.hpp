// SPDX-License-Identifier: Apache-2.0
// Private to plumb::plot: drawing one Panel with PLplot (plplot_draw.cpp), for
// plplot_backend.cpp. Call between plinit and plend.
#pragma once

#include <string>

#include "plumb/plot/figure.hpp"

namespace plumb::plot {

// The panel inside the page rectangle x0..x1, y0..y1 (fractions of the page).
void draw_panel(const Panel& p, double x0, double x1, double y0, double y1);
// Text with PLplot's escape character '#' doubled.
std::string escape_text(const std::string& s);
// Colour map 0 of the Colour enum (and the grid and band colours).
void set_palette();

}  // namespace plumb::plot
