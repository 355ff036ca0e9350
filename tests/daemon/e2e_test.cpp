// SPDX-License-Identifier: Apache-2.0
// End to end: the real plumbsim and plumbd binaries over ptys, a real SQLite file. With the
// simulated mounting stored as a calibration, corrected values match the scenario's true tilt.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <limits>

#include "plumb/storage/reader.hpp"
#include "plumb/storage/writer.hpp"
#include "process_util.hpp"
#include "rig.hpp"
#include "tower_toml.hpp"

namespace {

using namespace plumb::testing;  // the support library (tests/support)
using namespace std::chrono_literals;

// Two levels on one 115200-baud bus. jy: JingYan, straight; wit: WitMotion turned 90 deg,
// reporting in its own right-handed axes (device x = -Y, device y = -X), which the
// configuration undoes (x = -dev_y, y = -dev_x). True tower tilts are the scenario's literals.
constexpr double kJyTrueX = 0.05, kJyTrueY = -0.03;
constexpr double kWitTrueX = 0.08, kWitTrueY = -0.05;

const std::string kScenario = one_bus_scenario_json(7, R"(
      {"id": "jy", "preset": "jingyan-tll90s", "address": 1,
       "tilt": {"x_deg": 0.05, "y_deg": -0.03},
       "mount": {"offset_x_deg": 0.2, "offset_y_deg": -0.1, "yaw_deg": 1.5},
       "noise_deg": 0.001},
      {"id": "wit", "preset": "witmotion-wt901c-485", "address": 80,
       "tilt": {"x_deg": 0.08, "y_deg": -0.05},
       "mount": {"offset_x_deg": -0.15, "offset_y_deg": 0.25, "yaw_deg": 91.0},
       "noise_deg": 0.002, "device_x": "-Y", "device_y": "-X"})");

std::string config_text(const TempDir& dir) {
  return tower_toml("e2e", {{"L1", 10.0}, {"L2", 20.0}}) +
         modbus_bus_toml(dir / "bus/bus0", kBusTimings) + sensor_toml("jy", 1) +
         sensor_toml("wit", 0x50, 200, "L2", "witmotion-wt901c-485",
                     "x = \"-dev_y\"\ny = \"-dev_x\"\nyaw_deg = 90.0\n") +
         storage_socket_toml(dir / "state/plumb.db", dir / "plumbd.sock", "batch_max_ms = 100\n");
}

void write(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

// The inverse of the simulated mounting (sim/README.md: [sin X, sin Y] = R2(-psi) [sin X_T,
// sin Y_T] + sin(offset)) in the mounting model of conventions.md §6: yaw = psi - nominal
// yaw, k = -offset.
plumb::storage::Calibration mounting(const std::string& sensor, double yaw, double kx, double ky) {
  plumb::storage::Calibration c;
  c.sensor_id = sensor;
  c.model = "mounting";
  c.parameters = {{"yaw_deg", yaw, 0.0}, {"offset_x_deg", kx, 0.0}, {"offset_y_deg", ky, 0.0}};
  c.provenance_json = R"({"source":"e2e test: the simulated mounting"})";
  c.applied_by = "test";
  return c;
}

TEST(EndToEnd, CorrectedTiltMatchesTheSimulatedTruth) {
  TempDir dir;
  write(dir / "scenario.json", kScenario);
  write(dir / "plumbd.toml", config_text(dir));
  std::filesystem::create_directories(dir / "state");

  // Store the calibrations before the daemon starts: plumbd reads the active ones at start.
  std::int64_t jy_cal = 0, wit_cal = 0;
  {
    plumb::storage::WriterOptions w;
    w.db_path = dir / "state/plumb.db";
    auto writer = plumb::storage::Writer::start(w);
    auto a = writer->add_calibration(mounting("jy", 1.5, -0.2, 0.1), true, "e2e");
    auto b = writer->add_calibration(mounting("wit", 1.0, 0.15, -0.25), true, "e2e");
    auto ra = a.get();
    auto rb = b.get();
    ASSERT_TRUE(ra) << ra.error().message;
    ASSERT_TRUE(rb) << rb.error().message;
    jy_cal = *ra;
    wit_cal = *rb;
    writer->stop();
  }

  SimProcess sim(dir, dir / "scenario.json", 10s);
  ASSERT_TRUE(sim.ready()) << sim.err();
  DaemonProcess daemon(dir, dir / "plumbd.toml");
  // Until both sensors have at least 8 samples stored (about 3.5 s; far longer under ASan on
  // a loaded CI machine, so poll rather than sleep).
  (void)wait_committed(dir / "plumbd.sock", 24, 120s);
  ASSERT_EQ(daemon.stop(), 0) << read_file(dir / "d.err");
  const std::string log = read_file(dir / "d.err");
  EXPECT_NE(log.find("calibration"), std::string::npos) << log;

  auto reader = plumb::storage::Reader::open(dir / "state/plumb.db");
  ASSERT_TRUE(reader) << reader.error().message;
  struct Case {
    const char* id;
    double x, y;
    std::int64_t cal;
    double tol;
  };
  // Tolerance: a few noise sigmas plus the device quantisation (JingYan 0.001 deg,
  // WitMotion 180/32768 = 0.0055 deg).
  for (const Case& c : {Case{"jy", kJyTrueX, kJyTrueY, jy_cal, 0.006},
                        Case{"wit", kWitTrueX, kWitTrueY, wit_cal, 0.02}}) {
    SCOPED_TRACE(c.id);
    auto all = reader->samples(c.id, 0, std::numeric_limits<std::int64_t>::max());
    ASSERT_TRUE(all) << all.error().message;
    ASSERT_GE(all->size(), 8u) << log;
    double sx = 0, sy = 0;
    for (const auto& s : *all) {
      ASSERT_TRUE(s.sample.corrected.has_value());
      EXPECT_EQ(s.sample.corrected->calibration_id, c.cal);
      sx += s.sample.corrected->xt_deg;
      sy += s.sample.corrected->yt_deg;
    }
    const double n = static_cast<double>(all->size());
    EXPECT_NEAR(sx / n, c.x, c.tol);
    EXPECT_NEAR(sy / n, c.y, c.tol);
    // Uncorrected, the mounting offset alone (0.2 deg and more) would be far outside this.
    EXPECT_GT(std::abs(all->back().sample.x_deg - c.x), 0.1);
  }
  EXPECT_EQ(sim.stop(), 0);
}

}  // namespace
