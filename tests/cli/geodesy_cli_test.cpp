// SPDX-License-Identifier: Apache-2.0
// Runs the real plumbctl binary: `geodesy attitude` JSON contract on TV1, exit codes, located
// errors, face II / gon input, --layout, and `geodesy plan`.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "rig.hpp"

namespace {

using plumb::testing::CliRun;

std::string temp_path(const std::string& name) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  return ::testing::TempDir() + "geodesy_cli_" + info->name() + "_" + name;
}

std::string write_file(const std::string& name, const std::string& text) {
  const std::string path = temp_path(name);
  std::ofstream(path) << text;
  return path;
}

CliRun plumbctl(const std::string& args) {
  return plumb::testing::run_plumbctl(args, temp_path("stdout"), temp_path("stderr"));
}

const std::string kTv1 =
    "prism,hz_deg,v_deg,s_m\n"
    "P1,9.84113176,92.01533623,9.952512246\n"
    "P2,10.23072649,91.9543393,10.14019569\n"
    "P3,10.92995574,92.01892062,9.885319695\n";

TEST(GeodesyCli, AttitudeJsonContractOnTv1) {
  const std::string f = write_file("tv1.csv", kTv1);
  const CliRun r = plumbctl("geodesy attitude '" + f + "' --omega 0 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_NEAR(j.at("alpha_deg").get<double>(), 30.0, 1e-6);
  EXPECT_NEAR(j.at("beta_deg").get<double>(), -1.2, 1e-6);
  EXPECT_NEAR(j.at("gamma_deg").get<double>(), 0.5, 1e-6);
  EXPECT_NEAR(j.at("sigma").at("alpha_deg").get<double>(), 0.2818, 5e-5);
  EXPECT_NEAR(j.at("sigma").at("beta_deg").get<double>(), 0.0594, 5e-5);
  EXPECT_NEAR(j.at("sigma").at("gamma_deg").get<double>(), 0.0558, 5e-5);
  EXPECT_TRUE(j.at("oriented").get<bool>());
  EXPECT_EQ(j.at("method"), "three_prism");
  EXPECT_NEAR(j.at("s12_m").get<double>(), 0.2, 1e-8);
  EXPECT_NEAR(j.at("theta_deg").get<double>(), 90.0, 1e-5);
}

TEST(GeodesyCli, RowOrderFaceTwoAndExtraColumns) {
  // Rows shuffled, P2 measured in both faces, an extra column: same answer.
  const std::string f = write_file("faces.csv",
                                   "# comment\n"
                                   "prism,note,hz_deg,v_deg,s_m\n"
                                   "P3,x,10.92995574,92.01892062,9.885319695\n"
                                   "P2,face2,190.23072649,268.0456607,10.14019569\n"
                                   "P1,,9.84113176,92.01533623,9.952512246\n"
                                   "P2,face1,10.23072649,91.9543393,10.14019569\n");
  const CliRun r = plumbctl("geodesy attitude '" + f + "' --omega 0 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_NEAR(j.at("beta_deg").get<double>(), -1.2, 1e-6);
  EXPECT_NEAR(j.at("gamma_deg").get<double>(), 0.5, 1e-6);
}

TEST(GeodesyCli, GonInputAndUnorientedAlpha) {
  // TV1 in gon with plain hz/v columns and a circle orientation of 10 deg (Hz = A - 10 deg).
  std::ostringstream s;
  s.precision(12);
  s << "prism,hz,v,s_m\n";
  const double hz[] = {9.84113176, 10.23072649, 10.92995574};
  const double v[] = {92.01533623, 91.9543393, 92.01892062};
  const double d[] = {9.952512246, 10.14019569, 9.885319695};
  for (int i = 0; i < 3; ++i) {
    s << "P" << i + 1 << "," << std::fmod(hz[i] + 350.0, 360.0) / 0.9 << "," << v[i] / 0.9 << ","
      << d[i] << "\n";
  }
  const std::string f = write_file("gon.csv", s.str());
  CliRun r = plumbctl("geodesy attitude '" + f + "' --angle-unit gon --omega 10 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  EXPECT_NEAR(j.at("alpha_deg").get<double>(), 30.0, 1e-6);
  EXPECT_NEAR(j.at("beta_deg").get<double>(), -1.2, 1e-6);
  r = plumbctl("geodesy attitude '" + f + "' --angle-unit gon --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  j = nlohmann::json::parse(r.out);
  EXPECT_FALSE(j.at("oriented").get<bool>());
  EXPECT_EQ(j.at("alpha_reference"), "circle_zero");
  EXPECT_NEAR(j.at("alpha_deg").get<double>(), 20.0, 1e-6);
  EXPECT_NEAR(j.at("gamma_deg").get<double>(), 0.5, 1e-6);
}

TEST(GeodesyCli, LayoutUsesTheLeastSquaresFit) {
  const std::string f = write_file("tv1.csv", kTv1);
  const std::string l =
      write_file("layout.csv", "prism,n_m,e_m,u_m\nP1,0,0,0\nP2,0.2,0,0\nP3,0,0.2,0\n");
  CliRun r = plumbctl("geodesy attitude '" + f + "' --omega 0 --layout '" + l + "' --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j.at("method"), "least_squares");
  EXPECT_NEAR(j.at("beta_deg").get<double>(), -1.2, 1e-6);
  EXPECT_EQ(j.at("residuals").size(), 3u);
  EXPECT_TRUE(j.at("layout_ok").get<bool>());
  EXPECT_TRUE(j.contains("sigma0"));
  EXPECT_GT(j.at("sigma").at("beta_deg").get<double>(), 0.0);
  // A layout 3 cm off is caught by the distance check (not an error: a finding).
  const std::string bad =
      write_file("bad.csv", "prism,n_m,e_m,u_m\nP1,0,0,0\nP2,0.2,0,0\nP3,0,0.23,0\n");
  r = plumbctl("geodesy attitude '" + f + "' --omega 0 --layout '" + bad + "' --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  j = nlohmann::json::parse(r.out);
  EXPECT_FALSE(j.at("layout_ok").get<bool>());
}

TEST(GeodesyCli, TableAndCsvOutput) {
  const std::string f = write_file("tv1.csv", kTv1);
  CliRun r = plumbctl("geodesy attitude '" + f + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("UNORIENTED"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("-1.200000"), std::string::npos) << r.out;
  r = plumbctl("geodesy attitude '" + f + "' --omega 0 --csv");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out.rfind("method,oriented,alpha_deg,beta_deg,gamma_deg,", 0), 0u) << r.out;
}

TEST(GeodesyCli, UsageErrorsExit2) {
  const std::string f = write_file("tv1.csv", kTv1);
  EXPECT_EQ(plumbctl("geodesy attitude").exit_code, 2);
  EXPECT_EQ(plumbctl("geodesy attitude '" + f + "' --json --csv").exit_code, 2);
  EXPECT_EQ(plumbctl("geodesy attitude '" + f + "' --angle-unit rad").exit_code, 2);
  EXPECT_EQ(plumbctl("geodesy attitude '" + f + "' --omega abc").exit_code, 2);
  EXPECT_EQ(plumbctl("geodesy attitude '" + f + "' --no-such-flag").exit_code, 2);
  EXPECT_EQ(plumbctl("geodesy plan --distance -5").exit_code, 2);
  EXPECT_EQ(plumbctl("geodesy attitude '" + f + "' --dist-sigma-mm -1").exit_code, 2);
}

TEST(GeodesyCli, MalformedFileNamesFileLineColumnAndExits3) {
  const std::string f = write_file("bad.csv",
                                   "prism,hz_deg,v_deg,s_m\n"
                                   "P1,9.84113176,92.01533623,9.952512246\n"
                                   "# a comment line still counts\n"
                                   "P2,10.23072649,9l.9543393,10.14019569\n"
                                   "P3,10.92995574,92.01892062,9.885319695\n");
  const CliRun r = plumbctl("geodesy attitude '" + f + "' --omega 0 --json");
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_NE(r.err.find(f + ":4:16:"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("v_deg"), std::string::npos) << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;
  // Other input errors: missing file, missing column, bad DDD.MMSS, V out of range, s <= 0.
  EXPECT_EQ(plumbctl("geodesy attitude '" + temp_path("nope.csv") + "'").exit_code, 3);
  const std::string nocol = write_file("nocol.csv", "prism,hz_deg,s_m\nP1,1,2\n");
  CliRun m = plumbctl("geodesy attitude '" + nocol + "'");
  EXPECT_EQ(m.exit_code, 3);
  EXPECT_NE(m.err.find(nocol + ":1:"), std::string::npos) << m.err;
  const std::string dms = write_file("dms.csv", "prism,hz_dms,v_dms,s_m\nP1,10.6500,92.0100,9.9\n");
  m = plumbctl("geodesy attitude '" + dms + "'");
  EXPECT_EQ(m.exit_code, 3);
  EXPECT_NE(m.err.find(dms + ":2:4:"), std::string::npos) << m.err;
  const std::string range = write_file("range.csv", "prism,hz_deg,v_deg,s_m\nP1,10,361,9.9\n");
  EXPECT_EQ(plumbctl("geodesy attitude '" + range + "'").exit_code, 3);
  const std::string zero = write_file("zero.csv", "prism,hz_deg,v_deg,s_m\nP1,10,91,0\n");
  m = plumbctl("geodesy attitude '" + zero + "'");
  EXPECT_EQ(m.exit_code, 3);
  EXPECT_NE(m.err.find(zero + ":2:10:"), std::string::npos) << m.err;
  const std::string dup =
      write_file("dup.csv", "prism,n_m,e_m,u_m\nP1,0,0,0\nP1,0.2,0,0\nP3,0,0.2,0\n");
  const std::string tv1 = write_file("tv1.csv", kTv1);
  m = plumbctl("geodesy attitude '" + tv1 + "' --layout '" + dup + "'");
  EXPECT_EQ(m.exit_code, 3);
  EXPECT_NE(m.err.find(dup + ":3:1:"), std::string::npos) << m.err;
}

TEST(GeodesyCli, DegenerateGeometryExits4) {
  // All three on one line of sight (collinear), only two prisms, P2/P3 swapped.
  const std::string line = write_file("line.csv",
                                      "prism,hz_deg,v_deg,s_m\n"
                                      "P1,0,90,10\nP2,0,90,10.3\nP3,0,90,10.6\n");
  CliRun r = plumbctl("geodesy attitude '" + line + "' --omega 0 --json");
  EXPECT_EQ(r.exit_code, 4);
  EXPECT_NE(r.err.find("collinear"), std::string::npos) << r.err;
  EXPECT_TRUE(r.out.empty());
  const std::string two = write_file("two.csv",
                                     "prism,hz_deg,v_deg,s_m\n"
                                     "P1,9.84113176,92.01533623,9.952512246\n"
                                     "P2,10.23072649,91.9543393,10.14019569\n");
  r = plumbctl("geodesy attitude '" + two + "'");
  EXPECT_EQ(r.exit_code, 4);
  EXPECT_NE(r.err.find("too_few_prisms"), std::string::npos) << r.err;
  const std::string swapped = write_file("swapped.csv",
                                         "prism,hz_deg,v_deg,s_m\n"
                                         "P1,9.84113176,92.01533623,9.952512246\n"
                                         "P3,10.23072649,91.9543393,10.14019569\n"
                                         "P2,10.92995574,92.01892062,9.885319695\n");
  r = plumbctl("geodesy attitude '" + swapped + "'");
  EXPECT_EQ(r.exit_code, 4);
  EXPECT_NE(r.err.find("wrong_side"), std::string::npos) << r.err;
}

TEST(GeodesyCli, PlanJsonAndMinimumSpacing) {
  const CliRun r =
      plumbctl("geodesy plan --distance 10 --spacing 0.2 0.5 --target-deg 0.01 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j.at("grid").size(), 2u);
  EXPECT_NEAR(j.at("grid")[0].at("sigma_beta_deg").get<double>(), 0.040, 0.002);
  ASSERT_EQ(j.at("min_spacing").size(), 1u);
  EXPECT_NEAR(j.at("min_spacing")[0].at("spacing_m").get<double>() / 0.79, 1.0, 0.03);
  const CliRun t = plumbctl("geodesy plan");
  ASSERT_EQ(t.exit_code, 0) << t.err;
  EXPECT_NE(t.out.find("pitch / roll"), std::string::npos);
  // Unreachable target: computation error.
  EXPECT_EQ(plumbctl("geodesy plan --distance 10 --target-deg 0.000001").exit_code, 4);
}

// geodesy observations: every polar observation of a real-job-shaped GSI file (two setups,
// code/remark blocks, a short word, DMS seconds of 60), one JSON object per line, warnings on
// stderr as FILE:LINE, exit 0; a file without observations exits 3.
TEST(GeodesyCli, ObservationsListsEveryObservationOfARealJob) {
  const std::string file = std::string(PLUMB_SOURCE_DIR) + "/tests/data/gsi/real_job_pitfalls.gsi";
  const CliRun r = plumbctl("geodesy observations '" + file + "' --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::istringstream lines(r.out);
  std::string line;
  std::vector<nlohmann::json> objs;
  while (std::getline(lines, line)) objs.push_back(nlohmann::json::parse(line));
  ASSERT_EQ(objs.size(), 6u);
  EXPECT_EQ(objs[0]["line"], 5);
  EXPECT_EQ(objs[0]["point"], "P1");
  EXPECT_NEAR(objs[0]["hz_deg"].get<double>(), 10.0 + 5.0 / 60.0, 1e-9);
  EXPECT_NEAR(objs[1]["v_deg"].get<double>(), 90.0 + 19.0 / 60.0, 1e-9);  // 60 s carried
  EXPECT_NEAR(objs[0]["s_m"].get<double>(), 10.0, 1e-9);
  EXPECT_EQ(objs[0]["face"], 1);
  EXPECT_EQ(objs[0]["time_utc"], "2026-12-18T10:15:00.000Z");
  EXPECT_EQ(objs[5]["point"], "P3");
  EXPECT_EQ(objs[5]["setup"], 1);
  for (const auto& o : objs)
    for (const char* k : {"line", "point", "hz_deg", "v_deg", "s_m", "face"})
      EXPECT_TRUE(o.contains(k)) << k;
  EXPECT_NE(r.err.find(file + ":3: warning:"), std::string::npos) << r.err;  // short word
  EXPECT_NE(r.err.find(file + ":9: warning: block not used"), std::string::npos) << r.err;

  // Face II as recorded (not reduced), no time_utc without block times.
  const std::string gsi =
      write_file("faces.gsi",
                 "*110001+00000000000000P1 21.003+0000000001000000 22.003+0000000027000000 "
                 "31..08+0000000001000000 \n");
  const CliRun f = plumbctl("geodesy observations '" + gsi + "' --json");
  ASSERT_EQ(f.exit_code, 0) << f.err;
  const auto o = nlohmann::json::parse(f.out);
  EXPECT_EQ(o["face"], 2);
  EXPECT_NEAR(o["v_deg"].get<double>(), 270.0, 1e-9);
  EXPECT_FALSE(o.contains("time_utc"));

  // CSV with a time column, forced format; table output names the format.
  const std::string csv = write_file(
      "obs.txt", "prism,hz_deg,v_deg,s_m,time_utc\nP1,10,90,10,2026-12-18T10:15:00.25Z\n");
  const CliRun c = plumbctl("geodesy observations '" + csv + "' --format csv --json");
  ASSERT_EQ(c.exit_code, 0) << c.err;
  EXPECT_EQ(nlohmann::json::parse(c.out)["time_utc"], "2026-12-18T10:15:00.250Z");
  const CliRun tbl = plumbctl("geodesy observations '" + csv + "' --format csv");
  EXPECT_EQ(tbl.exit_code, 0);
  EXPECT_NE(tbl.out.find("csv, 1 observations"), std::string::npos) << tbl.out;

  // No observation, unreadable file, malformed file: exit 3.
  const std::string only_station =
      write_file("station.gsi", "*110001+000000000000STN1 84..10+0000000000001000 \n");
  EXPECT_EQ(plumbctl("geodesy observations '" + only_station + "'").exit_code, 3);
  EXPECT_EQ(plumbctl("geodesy observations /nonexistent/file.gsi").exit_code, 3);
  const std::string bad = write_file(
      "bad.gsi", "*110001+00000000000000P1 21.003+00000000010.0000 22.003+0000000009000000 \n");
  const CliRun b = plumbctl("geodesy observations '" + bad + "'");
  EXPECT_EQ(b.exit_code, 3);
  EXPECT_NE(b.err.find("line 1, word 2 (WI 21)"), std::string::npos) << b.err;
}

}  // namespace
