// SPDX-License-Identifier: Apache-2.0
// Draws a Figure into a PNG or SVG file with PLplot (docs/plots.md "Why PLplot"): PNG with
// the cairo driver `pngcairo` (package plplot-driver-cairo), SVG with PLplot's own `svg`
// driver (package libplplot17), which writes the labels as SVG text. No X display, network
// or environment variable is needed: PLplot loads its drivers from the directory it was
// built with (PLPLOT_DRV_DIR, when set, overrides it).
#pragma once

#include <optional>
#include <string>

#include "plumb/plot/figure.hpp"
#include "plumb/result.hpp"

namespace plumb::plot {

enum class FileFormat : std::uint8_t { png, svg };

// By the file's extension, case-insensitive (".png", ".svg"); nullopt for anything else.
std::optional<FileFormat> format_for_path(const std::string& path);

// The PLplot device for a format: "pngcairo" or "svg".
const char* plplot_device(FileFormat f) noexcept;

// Writes the figure to `path` (format from the extension), width_px x height_px: into a
// temporary file beside it, renamed over `path` when complete, so a failure leaves any
// earlier file as it was. Errors (invalid_argument: unknown extension, empty figure;
// unsupported: the PLplot device is not installed, naming the package and driver
// directory; io_error: the file cannot be written) say which file and why.
Result<void> render_file(const Figure& figure, const std::string& path);

}  // namespace plumb::plot
