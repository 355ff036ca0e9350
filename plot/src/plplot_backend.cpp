// SPDX-License-Identifier: Apache-2.0
// A Figure drawn with PLplot into a PNG (pngcairo) or SVG (svg) file (plplot_backend.hpp,
// docs/plots.md). PLplot keeps one global stream: a render is plinit ... plend.
#include "plumb/plot/plplot_backend.hpp"

#include <plplot.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "plplot_draw.hpp"

namespace plumb::plot {

namespace {

// PLplot calls this on a fatal error and then exits the process with its result; every
// condition we know of (unknown device, unwritable file, empty figure) is checked first.
int on_plplot_exit(const char* message) {
  spdlog::error("PLplot: {}", message != nullptr ? message : "fatal error");
  return 70;  // plumbctl's "internal error" (cli/commands.hpp): a case not checked first
}

bool device_installed(const char* device) {
  // plgDevs fills caller-provided arrays of at most n entries.
  std::vector<const char*> menu(128, nullptr), names(128, nullptr);
  const char** menu_p = menu.data();
  const char** names_p = names.data();
  int n = 128;
  plgDevs(&menu_p, &names_p, &n);
  for (int i = 0; i < n; ++i)
    if (names[i] != nullptr && std::strcmp(names[i], device) == 0) return true;
  return false;
}

std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

}  // namespace

std::optional<FileFormat> format_for_path(const std::string& path) {
  const std::string ext = lower(std::filesystem::path(path).extension().string());
  if (ext == ".png") return FileFormat::png;
  if (ext == ".svg") return FileFormat::svg;
  return std::nullopt;
}

const char* plplot_device(FileFormat f) noexcept {
  return f == FileFormat::png ? "pngcairo" : "svg";
}

Result<void> render_file(const Figure& figure, const std::string& path) {
  const auto format = format_for_path(path);
  if (!format)
    return fail(Errc::invalid_argument, path + ": the file name must end in .png or .svg");
  if (figure.panels.empty()) return fail(Errc::invalid_argument, path + ": nothing to plot");
  if (figure.width_px < 100 || figure.height_px < 100 || figure.width_px > 10000 ||
      figure.height_px > 10000)
    return fail(Errc::invalid_argument, path + ": the size must be 100..10000 pixels a side");
  const char* device = plplot_device(*format);
  if (!device_installed(device))
    return fail(Errc::unsupported,
                std::string("PLplot has no '") + device + "' device in " + PLUMB_PLPLOT_DRV_DIR +
                    (*format == FileFormat::png ? " (install plplot-driver-cairo)"
                                                : " (install libplplot17)"));
  // Into a temporary file beside the target, renamed when complete.
  const std::string tmp = path + ".tmp-" + std::to_string(::getpid());
  {
    std::ofstream probe(tmp, std::ios::binary | std::ios::trunc);
    if (!probe) return fail(Errc::io_error, path + ": cannot write: " + std::strerror(errno));
  }
  plsexit(on_plplot_exit);
  plsdev(device);
  plsfnam(tmp.c_str());
  plspage(0.0, 0.0, figure.width_px, figure.height_px, 0, 0);
  plscolbg(255, 255, 255);
  plinit();
  set_palette();
  pladv(0);
  plschr(0.0, 0.62);
  plwidth(1.0);

  // The figure's title on the page, then the panels in a grid below it.
  const double title_h = figure.title.empty() ? 0.0 : 0.04;
  if (!figure.title.empty()) {
    plvpor(0.0, 1.0, 0.0, 1.0);
    plwind(0.0, 1.0, 0.0, 1.0);
    plcol0(1);
    plmtex("t", -2.0, 0.5, 0.5, escape_text(figure.title).c_str());
  }
  const int cols = std::max(1, figure.columns);
  const int n = static_cast<int>(figure.panels.size());
  const int rows = (n + cols - 1) / cols;
  const double cell_w = 1.0 / cols;
  const double cell_h = (1.0 - title_h) / rows;
  for (int i = 0; i < n; ++i) {
    const int r = i / cols, c = i % cols;
    const double top = 1.0 - title_h - r * cell_h;
    draw_panel(figure.panels[static_cast<std::size_t>(i)], c * cell_w, (c + 1) * cell_w,
               top - cell_h, top);
  }
  plend();

  std::error_code ec;
  if (std::filesystem::file_size(tmp, ec) == 0 || ec) {
    std::filesystem::remove(tmp, ec);
    return fail(Errc::io_error, path + ": PLplot wrote nothing");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string why = std::strerror(errno);
    std::filesystem::remove(tmp, ec);
    return fail(Errc::io_error, path + ": cannot write: " + why);
  }
  return {};
}

}  // namespace plumb::plot

#if defined(__SANITIZE_ADDRESS__)
// LeakSanitizer: fontconfig (through cairo/pango) keeps its font cache and libltdl the
// handle of the loaded PLplot driver until the process ends; neither is ours to free.
extern "C" const char* __lsan_default_suppressions() {
  return "leak:libfontconfig.so\nleak:libltdl.so\n";
}
#endif
