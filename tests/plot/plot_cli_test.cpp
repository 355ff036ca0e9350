// SPDX-License-Identifier: Apache-2.0
// plumbctl plot against a running plumbd polling plumbsim (docs/plots.md): history with its
// fault and calibration markers, the tower profile with a plumbness limit and since a
// reference, PNG and SVG files of the asked size, text charts as wide as $COLUMNS, and
// `plot calib --file` on the paper's Table 1. plumbctl runs with an empty environment
// (only PATH): PLplot must find its drivers without any variable, display or network.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "daemon_fixture.hpp"
#include "image_check.hpp"
#include "tower_toml.hpp"
#include "wait.hpp"

namespace {

using json = nlohmann::json;
using namespace std::chrono_literals;
using plumb::testing::one_bus_scenario_json;
using plumb::testing::request;

// One sensor "jy" that stops answering 3 s after the simulator starts, for 3 s: a fault and
// a recovery in its events.
const std::string kFaultScenario = one_bus_scenario_json(11, R"(
      {"id": "jy", "preset": "jingyan-tll90s", "address": 1,
       "tilt": {"x_deg": 0.05, "y_deg": -0.03}, "noise_deg": 0.001,
       "faults": [{"kind": "no_reply", "start_s": 3, "duration_s": 3}]})");

using CtlRun = plumb::testing::CliRun;

// One shell word: `w` in single quotes.
std::string quoted(const std::string& w) {
  std::string q = "'";
  for (char c : w) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

// plumbctl with only PATH (and COLUMNS when given) in its environment (env -i); stdout and
// stderr kept.
CtlRun plumbctl(const std::vector<std::string>& args, const std::string& dir,
                const std::string& columns = "") {
  std::string words;
  for (const auto& a : args) words += quoted(a) + " ";
  std::string env = "env -i PATH=/usr/bin:/bin ";
  if (!columns.empty()) env += "COLUMNS=" + quoted(columns) + " ";
  return plumb::testing::run_plumbctl(words, dir + "/ctl.out", dir + "/ctl.err", env);
}

// Columns of a UTF-8 line (every code point one column: braille, box drawing, ASCII).
std::size_t columns_of(const std::string& line) {
  std::size_t n = 0;
  for (unsigned char c : line) n += (c & 0xC0) != 0x80;
  return n;
}

template <class F>
bool eventually(F done, std::chrono::seconds bound = 60s) {
  return plumb::testing::eventually(done, bound, 200ms);
}

class PlotCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    daemon_ = std::make_unique<plumb::testing::Daemon>("", std::map<std::string, std::string>{},
                                                       kFaultScenario);
    ASSERT_TRUE(daemon_->ready()) << daemon_->log();
    const std::string sock = daemon_->socket();
    // A calibration change, then wait for the fault's recovery and for stored history.
    const json doc = {
        {"model", "additive"},
        {"parameters", {{"pitch_correction_deg", 0.01}, {"roll_correction_deg", 0.0}}}};
    auto applied = request(sock, "calib.apply", {{"sensor", "jy"}, {"document", doc}});
    ASSERT_TRUE(applied && (*applied)["ok"].get<bool>()) << (applied ? applied->dump() : "none");
    ASSERT_TRUE(eventually([&] {
      auto e = request(sock, "events", {{"sensor", "jy"}, {"kinds", {"sensor_state"}}});
      if (!e || !(*e)["ok"].get<bool>()) return false;
      for (const auto& ev : (*e)["result"]["events"])
        if (ev["detail"].get<std::string>().find("-> ok") != std::string::npos) return true;
      return false;
    })) << "no recovery event; log: "
        << daemon_->log();
    ASSERT_TRUE(eventually([&] {
      const std::int64_t now_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                                      std::chrono::system_clock::now().time_since_epoch())
                                      .count();
      auto h =
          request(sock, "history",
                  {{"sensor", "jy"}, {"from_utc_ns", now_ns - 180'000'000'000}, {"points", 300}});
      return h && (*h)["ok"].get<bool>() && (*h)["result"]["points"].size() >= 5;
    }));
  }
  static void TearDownTestSuite() { daemon_.reset(); }
  static std::string sock() { return daemon_->socket(); }
  static std::string dir() { return daemon_->dir().path(); }
  static inline std::unique_ptr<plumb::testing::Daemon> daemon_;
};

TEST_F(PlotCli, HistoryPngAndSvg) {
  const std::string png = dir() + "/h.png", svg = dir() + "/h.svg";
  auto a = plumbctl({"plot", "history", "jy", "--from", "-3m", "--points", "300", "-o", png,
                     "--size", "900x600", "--socket", sock()},
                    dir());
  ASSERT_EQ(a.exit_code, 0) << a.err;
  EXPECT_EQ(a.out, png + ": PNG 900x600 px\n");
  EXPECT_TRUE(plumb::testing::drawn_png(png, 900, 600));

  auto b =
      plumbctl({"plot", "history", "jy", "--from", "-3m", "-o", svg, "--socket", sock()}, dir());
  ASSERT_EQ(b.exit_code, 0) << b.err;
  const auto s = plumb::testing::inspect_svg(svg);
  ASSERT_EQ(s.error, "");
  EXPECT_EQ(s.view_box, "0 0 1000 700");
  EXPECT_GT(s.lines, 40);
  std::string all;
  for (const auto& t : s.texts) all += t + "\n";
  EXPECT_NE(all.find("x_T [deg]"), std::string::npos) << all;
  EXPECT_NE(all.find("y_T [deg]"), std::string::npos);
  EXPECT_NE(all.find("calib "), std::string::npos) << "calibration marker label";
  EXPECT_NE(all.find("sensor fault"), std::string::npos) << "legend entry of the fault markers";
  EXPECT_NE(all.find("sensor recovered"), std::string::npos);
}

TEST_F(PlotCli, HistoryTextChartAsWideAsColumns) {
  auto r = plumbctl({"plot", "history", "jy", "--from", "-3m", "--socket", sock()}, dir(), "72");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::istringstream lines(r.out);
  std::string line, markers;
  int braille_rows = 0;
  std::size_t widest = 0;
  while (std::getline(lines, line)) {
    widest = std::max(widest, columns_of(line));
    if (line.find("\u2502") != std::string::npos || line.find("\u2524") != std::string::npos) {
      for (std::size_t i = 0; i + 2 < line.size(); ++i)
        if (static_cast<unsigned char>(line[i]) == 0xE2 &&
            (static_cast<unsigned char>(line[i + 1]) & 0xFC) == 0xA0) {
          ++braille_rows;
          break;
        }
    }
    if (line.find_first_not_of(" CFR") == std::string::npos && !line.empty()) markers += line;
  }
  EXPECT_LE(widest, 72u) << r.out;
  EXPECT_GE(widest, 60u) << r.out;
  EXPECT_GE(braille_rows, 2) << r.out;
  EXPECT_NE(markers.find('C'), std::string::npos) << r.out;
  EXPECT_NE(markers.find('F'), std::string::npos) << r.out;
  EXPECT_NE(markers.find('R'), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("y: x_T [deg], x: time"), std::string::npos) << r.out;
  // The bucket min..max band, shaded behind the mean (docs/plots.md "On a terminal").
  EXPECT_NE(r.out.find("  \u2591\u2591 bucket min..max  \u2824\u2824 bucket mean"),
            std::string::npos)
      << r.out;
}

// A span of a few minutes at the default 1000 buckets: buckets of a few tens of ms, shorter
// than the sensor's 200 ms poll interval, so each stored sample is a bucket of its own. The
// mean is still drawn as a line through them (cli/history_gaps.hpp; it was broken at every
// point, which left the file's panels empty), broken only at the 3 s silence of the fault.
TEST_F(PlotCli, HistoryOfAShortSpanJoinsItsSamples) {
  ASSERT_TRUE(eventually([&] {
    const std::int64_t now_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                                    std::chrono::system_clock::now().time_since_epoch())
                                    .count();
    auto h =
        request(sock(), "history",
                {{"sensor", "jy"}, {"from_utc_ns", now_ns - 180'000'000'000}, {"points", 1000}});
    return h && (*h)["ok"].get<bool>() && (*h)["result"]["points"].size() >= 40 &&
           (*h)["result"]["step_ns"].get<std::int64_t>() < 200'000'000;
  }));
  const std::string svg = dir() + "/short.svg";
  auto a =
      plumbctl({"plot", "history", "jy", "--from", "-3m", "-o", svg, "--socket", sock()}, dir());
  ASSERT_EQ(a.exit_code, 0) << a.err;
  const auto s = plumb::testing::inspect_svg(svg);
  ASSERT_EQ(s.error, "");
  // Of the 40 or more samples at most about 15 came before the fault: a line after it joins
  // 20 or more (the axes' and legend's lines have at most 6 points).
  EXPECT_GE(s.max_points, 20) << plumb::testing::slurp(svg).substr(0, 4000);
}

TEST_F(PlotCli, TowerProfileWithLimitAndSinceReference) {
  const std::string svg = dir() + "/t.svg", png = dir() + "/t.png";
  CtlRun a;
  ASSERT_TRUE(eventually([&] {  // the tower needs a fresh reading of every level
    a = plumbctl({"plot", "tower", "--limit-ratio", "0.0025", "-o", svg, "--socket", sock()},
                 dir());
    return a.exit_code == 0;
  })) << a.err;
  const auto s = plumb::testing::inspect_svg(svg);
  ASSERT_EQ(s.error, "");
  std::string all;
  for (const auto& t : s.texts) all += t + "\n";
  EXPECT_NE(all.find("limit 0.25 % of height"), std::string::npos) << all;
  EXPECT_NE(all.find("height above the base [m]"), std::string::npos);
  EXPECT_NE(all.find("east d_E [mm]"), std::string::npos);
  EXPECT_NE(all.find("top"), std::string::npos);
  // The limit at the 30 m top is 75 mm (the displacement itself is a few mm): the axes run
  // to about +/- 82 mm, so the largest tick label is between 50 and 100 mm.
  double widest = 0.0;
  for (const auto& t : s.texts) {
    char* end = nullptr;
    const double v = std::strtod(t.c_str(), &end);
    if (end != t.c_str() && *end == '\0') widest = std::max(widest, std::fabs(v));
  }
  EXPECT_GE(widest, 50.0) << all;
  EXPECT_LT(widest, 100.0) << all;

  auto ref = request(sock(), "tower.set_reference");
  ASSERT_TRUE(ref && (*ref)["ok"].get<bool>()) << (ref ? ref->dump() : "none");
  auto b = plumbctl(
      {"plot", "tower", "--since", "reference", "--frame", "tower", "-o", png, "--socket", sock()},
      dir());
  ASSERT_EQ(b.exit_code, 0) << b.err;
  EXPECT_TRUE(plumb::testing::drawn_png(png, 1000, 700));

  auto text = plumbctl({"plot", "tower", "--since", "reference", "--socket", sock()}, dir(), "90");
  ASSERT_EQ(text.exit_code, 0) << text.err;
  EXPECT_NE(text.out.find("change at"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("y: height above the base [m], x: displacement change [mm]"),
            std::string::npos)
      << text.out;
}

TEST_F(PlotCli, CalibFileTable1) {
  const std::string svg = dir() + "/c.svg";
  auto a = plumbctl({"plot", "calib", "--file", PLUMB_TABLE1_CSV, "-o", svg}, dir());
  ASSERT_EQ(a.exit_code, 0) << a.err;
  const auto s = plumb::testing::inspect_svg(svg);
  ASSERT_EQ(s.error, "");
  std::string all;
  for (const auto& t : s.texts) all += t + "\n";
  EXPECT_NE(all.find("mounting model residual"), std::string::npos) << all;
  EXPECT_NE(all.find("additive model residual"), std::string::npos);
  EXPECT_NE(all.find("measured roll (gamma) [deg]"), std::string::npos);
  EXPECT_NE(all.find("mounting yaw"), std::string::npos);
  auto text = plumbctl({"plot", "calib", "--file", PLUMB_TABLE1_CSV}, dir(), "100");
  ASSERT_EQ(text.exit_code, 0) << text.err;
  EXPECT_NE(text.out.find("o difference geodetic - measured"), std::string::npos) << text.out;
}

TEST_F(PlotCli, ClearErrors) {
  auto ext = plumbctl({"plot", "history", "jy", "-o", dir() + "/x.jpg", "--socket", sock()}, dir());
  EXPECT_EQ(ext.exit_code, 2) << ext.err;
  EXPECT_NE(ext.err.find("x.jpg: the file name must end in .png or .svg"), std::string::npos)
      << ext.err;
  auto size = plumbctl(
      {"plot", "history", "jy", "-o", dir() + "/x.png", "--size", "big", "--socket", sock()},
      dir());
  EXPECT_EQ(size.exit_code, 2);
  EXPECT_NE(size.err.find("--size"), std::string::npos);
  auto sensor = plumbctl({"plot", "history", "nope", "--socket", sock()}, dir());
  EXPECT_EQ(sensor.exit_code, 2) << sensor.err;
  auto both = plumbctl({"plot", "calib"}, dir());
  EXPECT_EQ(both.exit_code, 2);
  auto missing = plumbctl({"plot", "calib", "--file", dir() + "/none.csv"}, dir());
  EXPECT_EQ(missing.exit_code, 3);
  EXPECT_NE(missing.err.find("none.csv"), std::string::npos) << missing.err;
  auto down = plumbctl({"plot", "tower", "--socket", dir() + "/no.sock"}, dir());
  EXPECT_EQ(down.exit_code, 5);
}

}  // namespace
