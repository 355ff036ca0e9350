// End to end, the field calibration of issue 11 through the socket: the real plumbsim playing
// the calibration rig (14 positions, one `next` per position on its stdin, its events on
// stdout), the real plumbd polling the sensor, the real plumbctl. The rig part (readings
// follow the platform, the job file holds every position) always runs; the session part
// (`calib session start/mark/stop/add/show`, `calib solve --session`, `calib apply
// --session`) runs when plumbctl has those commands and is reported as skipped otherwise.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>

#include "plumb/model/gsi.hpp"
#include "plumb/storage/reader.hpp"
#include "plumb/time.hpp"
#include "process_util.hpp"
#include "socket_client.hpp"

namespace {

using plumb::testing::Child;
using plumb::testing::TempDir;
using namespace std::chrono_literals;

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
)";
}

// Runs plumbctl with the daemon's socket; returns (exit status, stdout).
std::pair<int, std::string> plumbctl(const TempDir& dir, const std::string& args) {
  const std::string out = dir / "ctl.out";
  const std::string cmd = "PLUMB_SOCKET='" + dir / "plumbd.sock" + "' '" +
                          std::string(PLUMBCTL_PATH) + "' " + args + " > '" + out + "' 2> '" +
                          dir / "ctl.err" + "'";
  const int st = std::system(cmd.c_str());
  return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, plumb::testing::read_file(out)};
}

TEST(CalibEndToEnd, RigSessionSolveApplyRecoversTheMounting) {
  TempDir dir;
  // The shipped 14-position rig, made faster: the platform holds each position until `next`.
  nlohmann::json sc = nlohmann::json::parse(
      plumb::testing::read_file(std::string(PLUMB_SOURCE_DIR) + "/sim/scenarios/calib14.json"));
  sc["buses"][0]["baud"] = 115200;
  sc["calibration"]["move_s"] = 0.6;
  sc["calibration"]["settle_s"] = 1.0;
  sc["calibration"]["pointing_s"] = 0.15;
  std::ofstream(dir / "scenario.json") << sc.dump(2);
  std::ofstream(dir / "plumbd.toml") << config_text(dir);
  std::system(("mkdir -p '" + dir / "state" + "' '" + dir / "bus" + "'").c_str());
  ASSERT_EQ(::mkfifo((dir / "ctl").c_str(), 0600), 0);

  // plumbsim's stdin is the fifo; the test holds it open read-write so it never sees EOF.
  Child sim({"/bin/sh", "-c",
             "exec '" + std::string(PLUMBSIM_PATH) + "' --scenario '" + dir / "scenario.json" +
                 "' --link-dir '" + dir / "bus" + "' --calib-gsi '" + dir / "job.gsi" +
                 "' --calib-truth '" + dir / "truth.json" + "' < '" + dir / "ctl" + "'"},
            {}, dir / "sim.out", dir / "sim.err");
  const int ctl = ::open((dir / "ctl").c_str(), O_RDWR);
  ASSERT_GE(ctl, 0);
  ASSERT_TRUE(plumb::testing::wait_for_text(dir / "sim.out", "\"bus\":\"bus0\"", 20s))
      << plumb::testing::read_file(dir / "sim.err");
  Child daemon({PLUMBD_PATH, "--config", dir / "plumbd.toml"}, {}, dir / "d.out", dir / "d.err");
  const auto up = std::chrono::steady_clock::now() + 60s;
  while (std::chrono::steady_clock::now() < up) {
    auto r = plumb::testing::request(dir / "plumbd.sock", "status", {}, 2s);
    if (r && r->value("ok", false) &&
        (*r)["result"]["health"]["samples_committed"].get<std::uint64_t>() >= 3)
      break;
    std::this_thread::sleep_for(100ms);
  }

  // Does plumbctl have the session commands (helper calib-daemon)?
  std::string session_id;
  auto [st, out] = plumbctl(dir, "calib session start cal1 --label rig --json");
  if (st == 0) {
    auto j = nlohmann::json::parse(out, nullptr, false);
    if (!j.is_discarded() && j.contains("id")) session_id = j["id"].dump();
    if (!session_id.empty() && session_id.front() == '"') session_id = j["id"].get<std::string>();
  }
  const std::string session_missing =
      session_id.empty() ? "plumbctl calib session start: exit " + std::to_string(st) + ", " +
                               plumb::testing::read_file(dir / "ctl.err")
                         : "";

  const int n = 14;
  for (int k = 1; k <= n; ++k) {
    ASSERT_EQ(::write(ctl, "next\n", 5), 5);
    const std::string ev = "\"calibration\":\"observed\",\"gsi\":\"" + dir / "job.gsi" +
                           "\",\"position\":" + std::to_string(k) + ",";
    ASSERT_TRUE(plumb::testing::wait_for_text(dir / "sim.out", ev, 60s))
        << plumb::testing::read_file(dir / "sim.out");
    if (!session_id.empty()) {
      auto [ms, mo] = plumbctl(dir, "calib session mark " + session_id);
      EXPECT_EQ(ms, 0) << mo << plumb::testing::read_file(dir / "ctl.err");
    }
  }
  ASSERT_TRUE(plumb::testing::wait_for_text(dir / "sim.out", "\"calibration\":\"done\"", 10s));
  const auto truth = nlohmann::json::parse(plumb::testing::read_file(dir / "truth.json"));

  // The rig part: the job holds 14 positions x 6 pointings that model/'s parser reads, and
  // the daemon stored readings that follow the platform (raw x_deg/y_deg = the noise-free
  // sensor readings of the truth file, in each settled window, within the sensor noise).
  auto gsi = plumb::model::parse_gsi(plumb::testing::read_file(dir / "job.gsi"));
  ASSERT_TRUE(gsi) << gsi.error().message;
  EXPECT_EQ(gsi->observations.size(), static_cast<std::size_t>(6 * n));
  EXPECT_TRUE(gsi->has_time_words);
  {
    auto reader = plumb::storage::Reader::open(dir / "state/plumb.db");
    ASSERT_TRUE(reader) << reader.error().message;
    auto all = reader->samples("cal1", 0, std::numeric_limits<std::int64_t>::max());
    ASSERT_TRUE(all) << all.error().message;
    for (int k = 0; k < n; ++k) {
      const auto& p = truth["positions"][k];
      // settled .. observed, as UTC strings: find the samples between the event times.
      const std::string key =
          "\"calibration\":\"settled\",\"position\":" + std::to_string(k + 1) + ",";
      const std::string sim_out = plumb::testing::read_file(dir / "sim.out");
      const auto at = sim_out.find(key);
      ASSERT_NE(at, std::string::npos);
      const auto line_end = sim_out.find('\n', at);
      const auto ev = nlohmann::json::parse(
          sim_out.substr(sim_out.rfind('\n', at) + 1, line_end - sim_out.rfind('\n', at) - 1));
      const std::int64_t from = ev["utc_ns"].get<std::int64_t>() + 200'000'000;
      const std::int64_t to = from + 1'500'000'000;  // settle + pointings, less a margin
      double sx = 0, sy = 0;
      int m = 0;
      for (const auto& s : *all)
        if (s.sample.time.utc_ns >= from && s.sample.time.utc_ns <= to) {
          sx += s.sample.x_deg;
          sy += s.sample.y_deg;
          ++m;
        }
      SCOPED_TRACE("position " + std::to_string(k + 1));
      ASSERT_GE(m, 3);
      // noise 0.002 deg per reading, JingYan steps of 0.001 deg
      EXPECT_NEAR(sx / m, p["sx_deg"].get<double>(), 0.004);
      EXPECT_NEAR(sy / m, p["sy_deg"].get<double>(), 0.004);
    }
  }

  if (session_id.empty()) {
    GTEST_SKIP() << "rig part passed; session part not run: " << session_missing;
  }
  auto [ss, so] = plumbctl(dir, "calib session stop " + session_id);
  ASSERT_EQ(ss, 0) << so << plumb::testing::read_file(dir / "ctl.err");
  auto [as, ao] = plumbctl(dir, "calib session add " + session_id + " '" + dir / "job.gsi" + "'");
  ASSERT_EQ(as, 0) << ao << plumb::testing::read_file(dir / "ctl.err");
  auto [hs, ho] = plumbctl(dir, "calib session show " + session_id + " --json");
  ASSERT_EQ(hs, 0) << ho << plumb::testing::read_file(dir / "ctl.err");
  auto [vs, vo] = plumbctl(dir, "calib solve --sensor cal1 --session " + session_id + " --json");
  ASSERT_EQ(vs, 0) << vo << plumb::testing::read_file(dir / "ctl.err");
  const auto rep = nlohmann::json::parse(vo);
  const auto& m = rep["mounting"];
  const auto& e = truth["expected"];
  for (const auto& [est, se, tr] : {std::tuple{"yaw_deg", "yaw_se_deg", "yaw_deg"},
                                    {"offset_pitch_deg", "offset_pitch_se_deg", "offset_pitch_deg"},
                                    {"offset_roll_deg", "offset_roll_se_deg", "offset_roll_deg"}}) {
    ASSERT_TRUE(m.contains(est) && m.contains(se)) << m.dump();
    const double v = m[est].get<double>(), s = m[se].get<double>(), t = e[tr].get<double>();
    std::fprintf(stderr, "calib e2e: %s = %.5f +- %.5f (truth %.5f, |d| = %.2f SE)\n", est, v, s, t,
                 std::fabs(v - t) / s);
    EXPECT_LE(std::fabs(v - t), 3 * s) << est;
  }
  auto [ps, po] = plumbctl(dir, "calib apply cal1 --session " + session_id + " --model mounting");
  ASSERT_EQ(ps, 0) << po << plumb::testing::read_file(dir / "ctl.err");
  // New corrected samples: the platform holds position 14, so xt/yt = its axis tilts.
  const std::int64_t applied = plumb::utc_ns();
  std::this_thread::sleep_for(100ms);
  const auto last = truth["positions"][n - 1];
  const auto end = std::chrono::steady_clock::now() + 30s;
  std::vector<plumb::storage::StoredSample> fresh;
  while (std::chrono::steady_clock::now() < end && fresh.size() < 10) {
    auto reader = plumb::storage::Reader::open(dir / "state/plumb.db");
    ASSERT_TRUE(reader);
    auto all =
        reader->samples("cal1", applied + 500'000'000, std::numeric_limits<std::int64_t>::max());
    ASSERT_TRUE(all);
    fresh.clear();
    for (auto& s : *all)
      if (s.sample.corrected) fresh.push_back(s);
    std::this_thread::sleep_for(200ms);
  }
  ASSERT_GE(fresh.size(), 10u);
  double xt = 0, yt = 0;
  for (const auto& s : fresh) {
    xt += s.sample.corrected->xt_deg;
    yt += s.sample.corrected->yt_deg;
  }
  EXPECT_NEAR(xt / static_cast<double>(fresh.size()), last["x_deg"].get<double>(), 0.05);
  EXPECT_NEAR(yt / static_cast<double>(fresh.size()), last["y_deg"].get<double>(), 0.05);
  ::close(ctl);
}

}  // namespace
