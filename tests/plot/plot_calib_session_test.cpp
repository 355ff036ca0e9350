// SPDX-License-Identifier: Apache-2.0
// Issue 13: `plumbctl plot calib --session ID` on a real calibration session (docs/plots.md
// "plot calib"): plumbsim plays the calibration rig (sim/scenarios/calib14.json, its first 8
// positions, made fast as in tests/daemon/calib_e2e_test.cpp), plumbd polls the sensor and the
// real plumbctl starts the session, marks each position, stops it, adds the rig's GSI job,
// then plots the session as PNG, SVG and a text chart. Checked: the PNG's IHDR size and
// colours, the SVG's title, legend, axis titles and tick labels (the measured tilts of the
// positions, down to about -3 deg, are on the x axes; the offsets on the y axes), and that the
// figure says what `calib solve --session` says (recommended model, mounting yaw).
#include <fcntl.h>
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>

#include "image_check.hpp"
#include "process_util.hpp"
#include "socket_client.hpp"

namespace {

using plumb::testing::Child;
using plumb::testing::TempDir;
using namespace std::chrono_literals;
using json = nlohmann::json;

constexpr int kPositions = 8;

std::string config_text(const TempDir& dir) {
  return R"([tower]
id = "rig"
x_azimuth_deg = 0.0
height_m = 30.0
[[level]]
name = "L1"
height_m = 10.0
[[bus]]
name = "bus0"
protocol = "modbus-rtu"
device = ")" +
         dir / "bus/bus0" + R"("
baud = 115200
response_timeout_ms = 200
byte_timeout_ms = 50
turnaround_ms = 5
[[sensor]]
id = "cal1"
bus = "bus0"
level = "L1"
driver = "jingyan-tll90s"
address = 1
poll_interval_ms = 100
[storage]
path = ")" +
         dir / "state/plumb.db" + R"("
batch_max_ms = 100
[socket]
path = ")" +
         dir / "plumbd.sock" + R"("
[calibration]
settled_window_s = 1.2
sensor_noise_deg = 0.008
)";
}

struct Ctl {
  int rc = -1;
  std::string out;
  std::string err;
};

Ctl plumbctl(const TempDir& dir, const std::string& args) {
  const std::string out = dir / "ctl.out", err = dir / "ctl.err";
  const std::string cmd = "COLUMNS=100 PLUMB_SOCKET='" + dir / "plumbd.sock" + "' '" +
                          std::string(PLUMBCTL_PATH) + "' " + args + " > '" + out + "' 2> '" + err +
                          "'";
  const int st = std::system(cmd.c_str());
  return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, plumb::testing::read_file(out),
          plumb::testing::read_file(err)};
}

TEST(PlotCalibSession, RigSessionPlotsAsPngSvgAndText) {
  TempDir dir;
  json sc = json::parse(plumb::testing::read_file(PLUMB_CALIB14_JSON));
  sc["buses"][0]["baud"] = 115200;
  // As calib_e2e_test.cpp: positions at least 2 s apart in the job's whole-second block
  // times, pointings of one position at most 1 s apart, so `--group-gap 1.5` groups them.
  sc["calibration"]["move_s"] = 1.5;
  sc["calibration"]["settle_s"] = 1.0;
  sc["calibration"]["pointing_s"] = 0.15;
  auto& positions = sc["calibration"]["positions"];
  positions.erase(positions.begin() + kPositions, positions.end());
  std::ofstream(dir / "scenario.json") << sc.dump(2);
  std::ofstream(dir / "plumbd.toml") << config_text(dir);
  std::system(("mkdir -p '" + dir / "state" + "' '" + dir / "bus" + "'").c_str());
  ASSERT_EQ(::mkfifo((dir / "ctl").c_str(), 0600), 0);
  Child sim({"/bin/sh", "-c",
             "exec '" + std::string(PLUMBSIM_PATH) + "' --scenario '" + dir / "scenario.json" +
                 "' --link-dir '" + dir / "bus" + "' --calib-gsi '" + dir / "job.gsi" +
                 "' --calib-truth '" + dir / "truth.json" + "' < '" + dir / "ctl" + "'"},
            {}, dir / "sim.out", dir / "sim.err");
  const int ctl = ::open((dir / "ctl").c_str(), O_RDWR);  // held open: plumbsim never sees EOF
  ASSERT_GE(ctl, 0);
  ASSERT_TRUE(plumb::testing::wait_for_text(dir / "sim.out", "\"bus\":\"bus0\"", 20s))
      << plumb::testing::read_file(dir / "sim.err");
  Child daemon({PLUMBD_PATH, "--config", dir / "plumbd.toml"}, {}, dir / "d.out", dir / "d.err");
  bool up = false;
  const auto until = std::chrono::steady_clock::now() + 60s;
  while (!up && std::chrono::steady_clock::now() < until) {
    auto r = plumb::testing::request(dir / "plumbd.sock", "status", {}, 2s);
    up = r && r->value("ok", false) &&
         (*r)["result"]["health"]["samples_committed"].get<std::uint64_t>() >= 3;
    if (!up) std::this_thread::sleep_for(100ms);
  }
  ASSERT_TRUE(up) << plumb::testing::read_file(dir / "d.err");

  auto started = plumbctl(dir, "calib session start cal1 --label plot --json");
  ASSERT_EQ(started.rc, 0) << started.err;
  const std::string id = std::to_string(json::parse(started.out)["session"].get<std::int64_t>());
  for (int k = 1; k <= kPositions; ++k) {
    ASSERT_EQ(::write(ctl, "next\n", 5), 5);
    const std::string ev = "\"calibration\":\"observed\",\"gsi\":\"" + dir / "job.gsi" +
                           "\",\"position\":" + std::to_string(k) + ",";
    ASSERT_TRUE(plumb::testing::wait_for_text(dir / "sim.out", ev, 60s))
        << plumb::testing::read_file(dir / "sim.out");
    auto m = plumbctl(dir, "calib session mark " + id + " --json");
    ASSERT_EQ(m.rc, 0) << m.err;
  }
  ASSERT_TRUE(plumb::testing::wait_for_text(dir / "sim.out", "\"calibration\":\"done\"", 10s));
  ::close(ctl);
  ASSERT_EQ(plumbctl(dir, "calib session stop " + id).rc, 0);
  auto added =
      plumbctl(dir, "calib session add " + id + " '" + dir / "job.gsi" + "' --group-gap 1.5");
  ASSERT_EQ(added.rc, 0) << added.out << added.err;
  auto solved = plumbctl(dir, "calib solve --sensor cal1 --session " + id + " --json");
  ASSERT_EQ(solved.rc, 0) << solved.err;
  const json rep = json::parse(solved.out);
  ASSERT_TRUE(rep["mounting"]["yaw_estimable"].get<bool>()) << solved.out;

  // PNG of the asked size, drawn (many colours: three series, grid, legend, text).
  const std::string png = dir / "calib.png", svg = dir / "calib.svg";
  auto p = plumbctl(dir, "plot calib --session " + id + " -o '" + png + "' --size 1200x500");
  ASSERT_EQ(p.rc, 0) << p.err;
  EXPECT_EQ(p.out, png + ": PNG 1200x500 px\n");
  const auto pi = plumb::testing::inspect_png(png);
  ASSERT_EQ(pi.error, "");
  EXPECT_EQ(pi.width, 1200u);
  EXPECT_EQ(pi.height, 500u);
  EXPECT_GT(pi.distinct_colours, 20u);
  EXPECT_GT(pi.non_white_fraction, 0.01);

  // SVG: what the figure says, and the measured tilts on its axes.
  auto s = plumbctl(dir, "plot calib --session " + id + " -o '" + svg + "'");
  ASSERT_EQ(s.rc, 0) << s.err;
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
  auto t = plumbctl(dir, "plot calib --session " + id);
  ASSERT_EQ(t.rc, 0) << t.err;
  EXPECT_NE(t.out.find("o difference geodetic - measured"), std::string::npos) << t.out;
  EXPECT_NE(t.out.find("session " + id + " of cal1"), std::string::npos) << t.out;

  // A session that does not exist: the daemon's not_found, plumbctl exit 2.
  auto missing = plumbctl(dir, "plot calib --session 999 -o '" + dir / "x.png" + "'");
  EXPECT_EQ(missing.rc, 2) << missing.err;
}

}  // namespace
