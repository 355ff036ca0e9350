// SPDX-License-Identifier: Apache-2.0
// Issue 13: `plumbctl plot calib --session ID` on a real calibration session (docs/plots.md
// "plot calib"): plumbsim plays the calibration rig (sim/scenarios/calib14.json, its first 8
// positions, made fast as in tests/daemon/calib_e2e_test.cpp), plumbd polls the sensor and the
// real plumbctl starts the session, marks each position, stops it, adds the rig's GSI job,
// then plots the session as PNG, SVG and a text chart. Checked: the PNG's IHDR size and
// colours, the SVG's title, legend, axis titles and tick labels (the measured tilts of the
// positions, down to about -3 deg, are on the x axes; the offsets on the y axes), and that the
// figure says what `calib solve --session` says (recommended model, mounting yaw).
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>

#include "calib_rig.hpp"
#include "image_check.hpp"
#include "process_util.hpp"
#include "rig.hpp"
#include "socket_client.hpp"

namespace {

using plumb::testing::TempDir;
using namespace std::chrono_literals;
using json = nlohmann::json;

constexpr int kPositions = 8;

// plumbctl `args` on dir/plumbd.sock, 100 columns wide.
plumb::testing::CliRun ctl(const TempDir& dir, const std::string& args) {
  return plumb::testing::run_plumbctl(args, dir / "ctl.out", dir / "ctl.err",
                                      "COLUMNS=100 PLUMB_SOCKET='" + dir / "plumbd.sock" + "' ");
}

TEST(PlotCalibSession, RigSessionPlotsAsPngSvgAndText) {
  TempDir dir;
  // As calib_e2e_test.cpp, the rig made fast, its first kPositions positions.
  std::ofstream(dir / "scenario.json")
      << plumb::testing::fast_calib_scenario(PLUMB_CALIB14_JSON, kPositions).dump(2);
  std::ofstream(dir / "plumbd.toml") << plumb::testing::calib_rig_config_toml(dir);
  plumb::testing::CalibRigSim sim(dir);
  ASSERT_TRUE(sim.ready()) << sim.err();
  plumb::testing::DaemonProcess daemon(dir, dir / "plumbd.toml");
  ASSERT_GE(plumb::testing::wait_committed(dir / "plumbd.sock", 3, 60s), 3)
      << plumb::testing::read_file(dir / "d.err");

  auto started = ctl(dir, "calib session start cal1 --label plot --json");
  ASSERT_EQ(started.exit_code, 0) << started.err;
  const std::string id = std::to_string(json::parse(started.out)["session"].get<std::int64_t>());
  for (int k = 1; k <= kPositions; ++k) {
    ASSERT_TRUE(sim.next());
    ASSERT_TRUE(sim.wait_observed(k, 60s)) << sim.out();
    auto m = ctl(dir, "calib session mark " + id + " --json");
    ASSERT_EQ(m.exit_code, 0) << m.err;
  }
  ASSERT_TRUE(plumb::testing::wait_for_text(dir / "sim.out", "\"calibration\":\"done\"", 10s));
  sim.close_control();
  ASSERT_EQ(ctl(dir, "calib session stop " + id).exit_code, 0);
  auto added = ctl(dir, "calib session add " + id + " '" + dir / "job.gsi" + "' --group-gap 1.5");
  ASSERT_EQ(added.exit_code, 0) << added.out << added.err;
  auto solved = ctl(dir, "calib solve --sensor cal1 --session " + id + " --json");
  ASSERT_EQ(solved.exit_code, 0) << solved.err;
  const json rep = json::parse(solved.out);
  ASSERT_TRUE(rep["mounting"]["yaw_estimable"].get<bool>()) << solved.out;

  // PNG of the asked size, drawn (many colours: three series, grid, legend, text).
  const std::string png = dir / "calib.png", svg = dir / "calib.svg";
  auto p = ctl(dir, "plot calib --session " + id + " -o '" + png + "' --size 1200x500");
  ASSERT_EQ(p.exit_code, 0) << p.err;
  EXPECT_EQ(p.out, png + ": PNG 1200x500 px\n");
  EXPECT_TRUE(plumb::testing::drawn_png(png, 1200, 500));

  // SVG: what the figure says, and the measured tilts on its axes.
  auto s = ctl(dir, "plot calib --session " + id + " -o '" + svg + "'");
  ASSERT_EQ(s.exit_code, 0) << s.err;
  const auto si = plumb::testing::inspect_svg(svg);
  ASSERT_EQ(si.error, "");
  EXPECT_EQ(si.view_box, "0 0 1000 700");
  std::string all;
  // Numeric texts: tick labels, and the positions' numbers 1..8 beside their points (so the
  // x range is read from the negative side, the y range from the labels with decimals).
  double lowest_tick = 0.0, highest_decimal_tick = 0.0;
  for (const auto& t : si.texts) {
    all += t + "\n";
    char* end = nullptr;
    const double v = std::strtod(t.c_str(), &end);
    if (end == t.c_str() || *end != '\0') continue;
    lowest_tick = std::min(lowest_tick, v);
    if (t.find('.') != std::string::npos) highest_decimal_tick = std::max(highest_decimal_tick, v);
  }
  const std::string title = "calibration session " + id + " of cal1 (" +
                            std::to_string(kPositions) + " positions): recommended model " +
                            rep["recommended"].get<std::string>();
  EXPECT_NE(all.find(title), std::string::npos) << all;
  EXPECT_NE(all.find(fmt::format("mounting yaw {:+.3f}", rep["mounting"]["yaw_deg"].get<double>())),
            std::string::npos)
      << all;
  for (const char* want :
       {"difference geodetic - measured", "additive model residual", "mounting model residual",
        "measured roll (gamma) [deg]", "measured pitch (beta) [deg]",
        "pitch difference / residual [deg]", "roll difference / residual [deg]"})
    EXPECT_NE(all.find(want), std::string::npos) << want << "\n" << all;
  // The rig's measured tilts reach about -3 deg (calib14.json, its first 8 positions): the
  // lowest x tick is -2 or -3 deg. The differences hold the mounting offsets (0.21 pitch,
  // -0.14 roll, calib14.json): the y ticks reach 0.2 deg, and stay below 1 deg.
  EXPECT_LE(lowest_tick, -2.0) << all;
  EXPECT_GT(lowest_tick, -5.0) << all;
  EXPECT_GE(highest_decimal_tick, 0.2) << all;
  EXPECT_LT(highest_decimal_tick, 1.0) << all;

  // Text chart on a 100-column terminal, with every position's symbol in the legend.
  auto t = ctl(dir, "plot calib --session " + id);
  ASSERT_EQ(t.exit_code, 0) << t.err;
  EXPECT_NE(t.out.find("o difference geodetic - measured"), std::string::npos) << t.out;
  EXPECT_NE(t.out.find("session " + id + " of cal1"), std::string::npos) << t.out;
  // The first panel's x range (measured roll) under its axis: its left end is the lowest
  // measured tilt less 5 % of the span, about -3 deg as on the SVG's axes.
  const auto axis = t.out.find("\u2514");
  ASSERT_NE(axis, std::string::npos) << t.out;
  const auto ends = t.out.find('\n', axis) + 1;
  const double x_left = std::strtod(t.out.c_str() + ends, nullptr);
  EXPECT_LE(x_left, -2.0) << t.out;
  EXPECT_GT(x_left, -5.0) << t.out;

  // A session that does not exist: the daemon's not_found, plumbctl exit 2.
  auto missing = ctl(dir, "plot calib --session 999 -o '" + dir / "x.png" + "'");
  EXPECT_EQ(missing.exit_code, 2) << missing.err;
}

}  // namespace
