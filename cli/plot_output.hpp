// SPDX-License-Identifier: Apache-2.0
// Shared by plumbctl's plot commands (plot_cmd.cpp, plot_calib_cmd.cpp; docs/plots.md): the
// output options and where a figure goes (a PNG/SVG file with -o, else a text chart).
#pragma once

#include <string>

#include "plumb/plot/figure.hpp"

namespace CLI {
class App;
}

namespace plumbctl {

struct PlotOutput {
  std::string file;               // -o: FILE.png or FILE.svg; empty: a text chart on stdout
  std::string size = "1000x700";  // --size WxH in pixels (files)
  std::string socket;             // --socket
};

// -o, --size and (with_socket) --socket on a plot subcommand.
void add_plot_output_options(CLI::App* cmd, PlotOutput& out, bool with_socket);

// Writes the figure as -o says (a line "FILE: PNG|SVG WxH px" on stdout), or prints the text
// chart as wide as the terminal on stdout. The exit code (commands.hpp): 0, 2 for a bad -o
// or --size, 3 when the file cannot be written, 5 when the PLplot device is missing.
int emit_figure(plumb::plot::Figure figure, const PlotOutput& out);

// plot calib (plot_calib_cmd.cpp), added to the plot group.
void register_plot_calib(CLI::App* plot, int* exit_code);

}  // namespace plumbctl
