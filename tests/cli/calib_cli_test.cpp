// SPDX-License-Identifier: Apache-2.0
// Tests of `plumbctl calib solve`: the real binary against CSV files (output, exit codes).
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <string>

#include "../model/field_sim.hpp"
#include "plumb/model/calibration.hpp"
#include "plumb/model/field_session.hpp"
#include "rig.hpp"
#include "temp_dir.hpp"

namespace {

namespace fs = std::filesystem;

using plumb::testing::CliRun;

// This process's scratch directory (ctest runs each test in a process of its own, two at a
// time: a directory shared between them let one test read the other's output).
fs::path temp_dir() {
  static const plumb::testing::TempDir dir("plumb-calib-cli");
  return dir.path();
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// Runs plumbctl with `args` (shell-quoted by the caller), capturing stdout, stderr, status.
CliRun plumbctl(const std::string& args) {
  const fs::path d = temp_dir();
  return plumb::testing::run_plumbctl(args, d / "stdout.txt", d / "stderr.txt");
}

fs::path write_file(const std::string& name, const std::string& text) {
  const fs::path p = temp_dir() / name;
  std::ofstream(p, std::ios::binary) << text;
  return p;
}

const std::string kTable1 = std::string(PLUMB_SOURCE_DIR) + "/examples/calib/table1.csv";
const std::string kHeader =
    "session,measured_pitch_deg,measured_roll_deg,geodetic_pitch_deg,geodetic_roll_deg";

TEST(CalibCli, Table1Json) {
  const CliRun r = plumbctl("calib solve '" + kTable1 + "' --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  const auto& p = j["additive"]["pitch"];
  const auto& q = j["additive"]["roll"];
  // The paper (docs/geodesy.md Table 1): 0.0978 / 0.0343 (0.03436), -0.2199 / 0.0403, n 14.
  EXPECT_NEAR(p["mean_deg"].get<double>(), 0.0978, 5e-5);
  EXPECT_NEAR(p["std_deg"].get<double>(), 0.03436, 5e-5);
  EXPECT_NEAR(p["se_deg"].get<double>(), 0.0092, 1e-4);
  EXPECT_EQ(p["n"].get<int>(), 14);
  EXPECT_TRUE(p["outliers"].empty());
  EXPECT_NEAR(q["mean_deg"].get<double>(), -0.2199, 5e-5);
  EXPECT_NEAR(q["std_deg"].get<double>(), 0.0403, 5e-5);
  EXPECT_EQ(q["n"].get<int>(), 14);
  EXPECT_TRUE(q["outliers"].empty());
  const auto& m = j["mounting"];
  for (const char* key :
       {"yaw_deg", "yaw_se_deg", "yaw_p_value", "yaw_significant", "offset_pitch_deg",
        "offset_roll_deg", "offset_pitch_se_deg", "offset_roll_se_deg", "yaw_estimable"})
    EXPECT_TRUE(m.contains(key)) << key;
  EXPECT_NEAR(m["yaw_deg"].get<double>(), -1.407, 1e-3);
  EXPECT_NEAR(m["yaw_p_value"].get<double>(), 0.0108, 1e-3);
  EXPECT_TRUE(m["yaw_significant"].get<bool>());
  EXPECT_EQ(j["recommended"], "mounting");
  EXPECT_EQ(j["residuals"].size(), 14u);
  EXPECT_EQ(j["residuals"][0]["session"], "1");
  EXPECT_NEAR(j["residuals"][0]["diff_pitch_deg"].get<double>(), 0.0308, 1e-9);
}

TEST(CalibCli, Table1TableAndCsv) {
  const CliRun t = plumbctl("calib solve '" + kTable1 + "'");
  ASSERT_EQ(t.exit_code, 0) << t.err;
  EXPECT_NE(t.out.find("+0.0978"), std::string::npos);
  EXPECT_NE(t.out.find("-0.2199"), std::string::npos);
  EXPECT_NE(t.out.find("Recommended: mounting"), std::string::npos);
  const CliRun c = plumbctl("calib solve '" + kTable1 + "' --csv");
  ASSERT_EQ(c.exit_code, 0) << c.err;
  std::size_t data_lines = 0, comment_lines = 0;
  std::size_t pos = 0;
  while (pos < c.out.size()) {
    const std::size_t end = c.out.find('\n', pos);
    const std::string line = c.out.substr(pos, end - pos);
    if (!line.empty() && line[0] == '#')
      ++comment_lines;
    else if (!line.empty())
      ++data_lines;
    pos = end == std::string::npos ? c.out.size() : end + 1;
  }
  EXPECT_EQ(data_lines, 15u);  // header + 14 sessions
  EXPECT_GE(comment_lines, 2u);
  EXPECT_NE(c.out.find("\n1,0.030800,-0.146900,"), std::string::npos);
}

TEST(CalibCli, OneTiltDirectionSaysNotEstimable) {
  std::string text = kHeader + "\n";
  // Five sessions at nearly one tilt (0.005 deg apart) with ~0.03 deg scatter.
  const double e[5][2] = {{0.02, -0.01}, {-0.03, 0.02}, {0.01, 0.03}, {0.0, -0.02}, {-0.01, 0.0}};
  for (int i = 0; i < 5; ++i) {
    const double bm = -1.0 + 0.001 * i, gm = 0.5 - 0.001 * i;
    text += std::to_string(i + 1) + "," + std::to_string(bm) + "," + std::to_string(gm) + "," +
            std::to_string(bm + 0.1 + e[i][0]) + "," + std::to_string(gm - 0.2 + e[i][1]) + "\n";
  }
  const CliRun r =
      plumbctl("calib solve '" + write_file("one_tilt.csv", text).string() + "' --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_FALSE(j["mounting"]["yaw_estimable"].get<bool>());
  EXPECT_TRUE(j["mounting"]["yaw_deg"].is_null());
  EXPECT_FALSE(j["mounting"]["yaw_significant"].get<bool>());
  EXPECT_EQ(j["recommended"], "additive");
}

TEST(CalibCli, SigmaColumnsWeightTheFit) {
  const std::string text = kHeader +
                           ",geodetic_pitch_sigma_deg,geodetic_roll_sigma_deg\n"
                           "a,-1.0,0.5,-0.9,0.3,0.03,0.03\n"
                           "b,0.8,-1.5,0.92,-1.69,0.04,0.04\n"
                           "c,1.9,1.2,1.97,1.02,0.02,0.02\n"
                           "d,-0.3,-2.0,-0.22,-2.21,0.05,0.05\n";
  const CliRun r = plumbctl("calib solve '" + write_file("sigma.csv", text).string() + "' --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_TRUE(j["mounting"]["weighted"].get<bool>());
  EXPECT_EQ(j["sessions"].get<int>(), 4);
}

TEST(CalibCli, ExitCodes) {
  // Malformed number: input error naming FILE:LINE:COL.
  const auto bad = write_file("bad.csv", kHeader + "\n1,-1.1,0.2,-1.0,0.1\n2,-1.2,x,-1.1,0.0\n");
  const CliRun r1 = plumbctl("calib solve '" + bad.string() + "'");
  EXPECT_EQ(r1.exit_code, 3);
  EXPECT_NE(r1.err.find("bad.csv:3:8"), std::string::npos) << r1.err;
  // Missing column.
  const auto nocol = write_file("nocol.csv", "session,measured_pitch_deg\n1,0.1\n");
  EXPECT_EQ(plumbctl("calib solve '" + nocol.string() + "'").exit_code, 3);
  // Negative sigma.
  const auto neg = write_file("neg.csv", kHeader + ",geodetic_pitch_sigma_deg\n1,0,0,0,0,-1\n");
  const CliRun r3 = plumbctl("calib solve '" + neg.string() + "'");
  EXPECT_EQ(r3.exit_code, 3);
  EXPECT_NE(r3.err.find("neg.csv:2:"), std::string::npos) << r3.err;
  // Missing file.
  EXPECT_EQ(plumbctl("calib solve /nonexistent/sessions.csv").exit_code, 3);
  // Duplicate session id.
  const auto dup = write_file("dup.csv", kHeader + "\n1,0,0,0,0\n1,0,0,0,0\n");
  EXPECT_EQ(plumbctl("calib solve '" + dup.string() + "'").exit_code, 3);
  // Well-formed but only one session: computation impossible.
  const auto one = write_file("one.csv", kHeader + "\n1,-1.1,0.2,-1.0,0.1\n");
  EXPECT_EQ(plumbctl("calib solve '" + one.string() + "'").exit_code, 4);
  // Usage errors.
  EXPECT_EQ(plumbctl("calib solve '" + kTable1 + "' --json --csv").exit_code, 2);
  EXPECT_EQ(plumbctl("calib solve").exit_code, 2);
}

// `plumbctl geodesy attitude` reads Leica GSI through model/gsi.hpp (issue 3): TV1 of
// docs/geodesy.md written as GSI-16 with both faces (deg to 1e-5, distances to 0.01 mm), so
// beta = -1.2 and gamma = 0.5 within the file's rounding (< 0.001 deg).
TEST(GeodesyGsiCli, AttitudeFromGsiFile) {
  const std::string gsi = std::string(PLUMB_SOURCE_DIR) + "/tests/data/gsi/tv1_two_faces.gsi";
  const CliRun r = plumbctl("geodesy attitude '" + gsi + "' --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_NEAR(j["beta_deg"].get<double>(), -1.2, 1e-3);
  EXPECT_NEAR(j["gamma_deg"].get<double>(), 0.5, 1e-3);
  ASSERT_EQ(j["prisms"].size(), 3u);
  EXPECT_EQ(j["prisms"][0]["n_face1"].get<int>(), 1);
  EXPECT_EQ(j["prisms"][0]["n_face2"].get<int>(), 1);
  EXPECT_NE(r.err.find("times: none in the file"), std::string::npos) << r.err;
  // --format gsi for a file without the extension.
  const auto copy = write_file("tv1_gsi.txt", slurp(gsi));
  const CliRun c = plumbctl("geodesy attitude '" + copy.string() + "' --format gsi --json");
  ASSERT_EQ(c.exit_code, 0) << c.err;
  EXPECT_NEAR(nlohmann::json::parse(c.out)["beta_deg"].get<double>(), -1.2, 1e-3);
  // A malformed word: input error with file, line and word.
  const auto bad = write_file("bad.gsi",
                              "11....+00000001 21.003+01000000 22.003+09000000 31..00+00010000 \n"
                              "11....+00000002 21.003+01000000 22.003+0900A000 31..00+00010000 \n");
  const CliRun b = plumbctl("geodesy attitude '" + bad.string() + "'");
  EXPECT_EQ(b.exit_code, 3);
  EXPECT_NE(b.err.find("bad.gsi: line 2, word 3 (WI 22)"), std::string::npos) << b.err;
}

// The two paths agree: a field session's table written by to_solve_csv and solved offline by
// `calib solve FILE` gives the estimator's result on to_calibration_sessions (the daemon's
// path), and the temperature block appears with its keys when the positions span 13 deg C.
TEST(CalibCli, FieldSessionCsvSolvesLikeTheSessions) {
  namespace pm = plumb::model;
  std::mt19937_64 rng(42);
  pm::testsim::SimOptions so;
  so.temp_start_c = 5.0;
  so.temp_step_c = 1.0;
  const auto sim = pm::testsim::simulate({0.7, 0.04, -0.09}, so, rng);
  auto table = pm::compute_field_session(sim.file, sim.marks, sim.readings);
  ASSERT_TRUE(table.has_value()) << table.error().message;
  const fs::path csv = write_file("field_session.csv", pm::to_solve_csv(*table));
  const CliRun r = plumbctl("calib solve '" + csv.string() + "' --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  auto rep = pm::estimate_calibration(pm::to_calibration_sessions(*table));
  ASSERT_TRUE(rep.has_value());
  ASSERT_TRUE(rep->mounting.yaw_estimable);
  EXPECT_NEAR(j["mounting"]["yaw_deg"].get<double>(), *rep->mounting.yaw_deg, 1e-6);
  EXPECT_NEAR(j["mounting"]["offset_pitch_deg"].get<double>(), rep->mounting.offset_pitch_deg,
              1e-7);
  EXPECT_NEAR(j["mounting"]["offset_roll_deg"].get<double>(), rep->mounting.offset_roll_deg, 1e-7);
  EXPECT_NEAR(j["mounting"]["yaw_se_deg"].get<double>(), *rep->mounting.yaw_se_deg, 1e-6);
  EXPECT_EQ(j["sessions"], 14);
  const auto& t = j["temperature"];
  EXPECT_TRUE(t["estimated"].get<bool>()) << t.dump();
  EXPECT_NEAR(t["temp_ref_c"].get<double>(), 11.5, 1e-9);
  EXPECT_NEAR(t["temp_span_c"].get<double>(), 13.0, 1e-9);
  for (const char* k : {"temp_coeff_x_deg_per_c", "temp_coeff_y_deg_per_c", "p_value",
                        "f_statistic", "significant", "not_estimated_reason"})
    EXPECT_TRUE(t.contains(k)) << k;
  EXPECT_FALSE(t["significant"].get<bool>());  // the simulation has no drift

  // Without the temperature column the block says why nothing was estimated.
  const CliRun n = plumbctl("calib solve '" + kTable1 + "' --json");
  ASSERT_EQ(n.exit_code, 0);
  const auto jn = nlohmann::json::parse(n.out);
  EXPECT_FALSE(jn["temperature"]["estimated"].get<bool>());
  EXPECT_NE(jn["temperature"]["not_estimated_reason"].get<std::string>().find("no temperature"),
            std::string::npos);
  const CliRun tbl = plumbctl("calib solve '" + csv.string() + "'");
  EXPECT_NE(tbl.out.find("Temperature coefficients"), std::string::npos) << tbl.out;
}

}  // namespace
