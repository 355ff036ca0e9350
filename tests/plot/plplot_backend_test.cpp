// SPDX-License-Identifier: Apache-2.0
// PLplot files of a known figure (plplot_backend.hpp): a PNG of the asked size that is not
// one colour, an SVG of the asked size with polylines and tick labels spanning the data, and
// clear errors that leave an earlier file alone.
#include "plumb/plot/plplot_backend.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "image_check.hpp"
#include "temp_dir.hpp"

namespace {

namespace fs = std::filesystem;
using namespace plumb::plot;

class PlplotFiles : public ::testing::Test {
 protected:
  plumb::testing::TempDir tmp_{"plumb-plot"};
  const std::string dir_ = tmp_.path();
};

// y from 0 to 10 over 200 points, with a band, a dashed line and two markers.
Figure known_figure() {
  Figure f;
  f.title = "known # figure";
  f.width_px = 640;
  f.height_px = 480;
  Panel p;
  p.title = "panel";
  p.x = {"time", "", AxisScale::time_utc_s, {}, {}, false};
  p.y = {"level", "mm", AxisScale::linear, {}, {}, false};
  Series s{"sine", {}, {}, SeriesStyle::line, Colour::blue, {}, {}};
  Band b{"min..max", {}, {}, {}, Colour::blue};
  for (int i = 0; i < 200; ++i) {
    const double t = 1.8e9 + 36.0 * i;
    const double v = 5.0 + 5.0 * std::sin(i * 0.05);
    s.x.push_back(t);
    s.y.push_back(v);
    b.x.push_back(t);
    b.lo.push_back(v - 0.1);
    b.hi.push_back(v + 0.1);
  }
  p.series.push_back(s);
  p.bands.push_back(b);
  p.series.push_back(
      {"limit", {1.8e9, 1.8e9 + 7200}, {9.0, 9.0}, SeriesStyle::dashed, Colour::red, {}, {}});
  p.markers.push_back({1.8e9 + 3600, MarkerKind::calibration, "calib 2"});
  p.markers.push_back({1.8e9 + 5400, MarkerKind::fault, "faulted"});
  f.panels.push_back(p);
  Panel q;
  q.x = {"east", "mm", AxisScale::linear, {}, {}, true};
  q.y = {"north", "mm", AxisScale::linear, {}, {}, true};
  q.equal_scale = true;
  q.series.push_back({"path",
                      {0.0, 1.0, 2.5},
                      {0.0, 2.0, 3.0},
                      SeriesStyle::line_points,
                      Colour::purple,
                      Symbol::circle,
                      {"base", "L1", "top"}});
  f.panels.push_back(q);
  f.columns = 2;
  return f;
}

TEST_F(PlplotFiles, PngHasTheSizeAndIsNotOneColour) {
  const std::string path = dir_ + "/a.png";
  auto r = render_file(known_figure(), path);
  ASSERT_TRUE(r) << r.error().message;
  plumb::testing::PngInfo png;
  ASSERT_TRUE(plumb::testing::drawn_png(path, 640, 480, &png));  // lines, text, band, palette
  EXPECT_LT(png.non_white_fraction, 0.6);
  EXPECT_FALSE(fs::exists(path + ".tmp-" + std::to_string(getpid())));
}

TEST_F(PlplotFiles, SvgHasTheSizeLinesAndTickLabelsOfTheData) {
  const std::string path = dir_ + "/a.SVG";  // extension case-insensitive
  auto r = render_file(known_figure(), path);
  ASSERT_TRUE(r) << r.error().message;
  const auto svg = plumb::testing::inspect_svg(path);
  ASSERT_EQ(svg.error, "");
  EXPECT_EQ(svg.view_box, "0 0 640 480");
  EXPECT_EQ(svg.width, "640pt");
  EXPECT_EQ(svg.height, "480pt");
  EXPECT_GT(svg.lines, 50);
  EXPECT_GE(svg.max_points, 150);  // the 200-point line, in one polyline
  // The y tick labels span the data (0..10, axis -0.5..10.5): a label at 0 and one at 10.
  double lo = 1e300, hi = -1e300;
  bool title = false;
  for (const auto& t : svg.texts) {
    if (t == "known # figure") title = true;
    char* end = nullptr;
    const double v = std::strtod(t.c_str(), &end);
    if (end == t.c_str() || *end != '\0') continue;
    if (v > 100) continue;  // not a y label
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  EXPECT_TRUE(title) << "the '#' is PLplot's escape character and must come through";
  EXPECT_LE(lo, 0.0);
  EXPECT_GE(hi, 10.0);
  EXPECT_GE(lo, -0.5);
  EXPECT_LE(hi, 10.5);
  bool time_label = false, units = false;
  for (const auto& t : svg.texts) {
    time_label |= t == "08:00" || t == "09:00";
    units |= t == "level [mm]";
  }
  EXPECT_TRUE(time_label);
  EXPECT_TRUE(units);
}

TEST_F(PlplotFiles, ErrorsNameTheFileAndKeepAnEarlierOne) {
  const Figure f = known_figure();
  auto bad_ext = render_file(f, dir_ + "/a.jpg");
  ASSERT_FALSE(bad_ext);
  EXPECT_EQ(bad_ext.error().code, plumb::Errc::invalid_argument);
  EXPECT_NE(bad_ext.error().message.find("a.jpg"), std::string::npos);

  auto no_dir = render_file(f, dir_ + "/missing/a.png");
  ASSERT_FALSE(no_dir);
  EXPECT_EQ(no_dir.error().code, plumb::Errc::io_error);
  EXPECT_NE(no_dir.error().message.find("missing/a.png"), std::string::npos);

  const std::string keep = dir_ + "/keep.png";
  std::ofstream(keep) << "earlier";
  Figure empty;
  auto nothing = render_file(empty, keep);
  ASSERT_FALSE(nothing);
  EXPECT_EQ(plumb::testing::slurp(keep), "earlier");
  Figure tiny = f;
  tiny.width_px = 10;
  EXPECT_FALSE(render_file(tiny, keep));
  EXPECT_EQ(plumb::testing::slurp(keep), "earlier");
}

TEST(FileFormat, ByExtension) {
  EXPECT_EQ(format_for_path("x.png"), FileFormat::png);
  EXPECT_EQ(format_for_path("dir.svg/x.Svg"), FileFormat::svg);
  EXPECT_EQ(format_for_path("png"), std::nullopt);
  EXPECT_STREQ(plplot_device(FileFormat::png), "pngcairo");
  EXPECT_STREQ(plplot_device(FileFormat::svg), "svg");
}

}  // namespace
