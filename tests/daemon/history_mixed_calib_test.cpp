// SPDX-License-Identifier: Apache-2.0
// Issue 13: a history point never mixes two calibrations without saying so (docs/protocol.md
// `history`: `calibration_id` null with `calibration_ids` when a point mixes them; plumbctl
// history --csv writes them as "0+ID"). Against the real plumbd polling plumbsim: samples
// stored uncalibrated (calibration 0), then a calibration applied through plumbctl, then
// more samples. Points of one raw sample each never mix; one point over the whole span
// mixes 0 and the new id, and says so (for rollup rows from the activation log).
#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "daemon_fixture.hpp"
#include "plumb/time.hpp"
#include "wait.hpp"

namespace {

using json = nlohmann::json;
using plumb::testing::Daemon;
using namespace std::chrono_literals;

plumb::testing::CliRun plumbctl(const Daemon& d, const std::string& args) {
  return plumb::testing::run_plumbctl(args + " --socket '" + d.socket() + "'", d.dir() / "ctl.out",
                                      d.dir() / "ctl.err");
}

// The `history` result of jy from `from_ns` to now in `points` buckets (null: no reply).
json history(const Daemon& d, std::int64_t from_ns, int points) {
  auto r = plumb::testing::request(
      d.socket(), "history", {{"sensor", "jy"}, {"from_utc_ns", from_ns}, {"points", points}});
  return r && (*r)["ok"].get<bool>() ? (*r)["result"] : json();
}

TEST(HistoryMixedCalibration, APointOverACalibrationChangeNamesBothIds) {
  const std::int64_t from_ns = plumb::utc_ns() - 60'000'000'000;
  Daemon d("");
  ASSERT_TRUE(d.ready()) << d.log();
  ASSERT_GE(plumb::testing::wait_committed(d.socket(), 5), 5) << d.log();

  const std::string doc = d.dir() / "cal.json";
  std::ofstream(doc) << R"({"model": "additive", "parameters": {"pitch_correction_deg": 0.01,
                            "roll_correction_deg": 0.0}})";
  auto a = plumbctl(d, "calib apply jy --file '" + doc + "' --json");
  ASSERT_EQ(a.exit_code, 0) << a.err;
  const auto id = json::parse(a.out)["calibration_id"].get<std::int64_t>();
  ASSERT_GT(id, 0);

  // Wait until samples corrected with it are stored. Points of one raw sample each (buckets
  // far shorter than the 200 ms poll interval) carry one calibration each: 0 before the
  // change, the new id after it, in time order.
  json many;
  int before = 0, after = 0;
  ASSERT_TRUE(plumb::testing::eventually(
      [&] {
        many = history(d, from_ns, 100000);
        before = after = 0;
        if (!many.is_object()) return false;
        for (const auto& q : many["points"]) (q["calibration_id"] == 0 ? before : after) += 1;
        return after >= 3;
      },
      60s, 100ms))
      << many.dump().substr(0, 3000) << "\n"
      << d.log();
  EXPECT_EQ(many["source"], "raw");
  EXPECT_GT(before, 0);
  std::int64_t last = 0;
  for (const auto& q : many["points"]) {
    ASSERT_FALSE(q.contains("calibration_ids")) << q.dump();
    const auto c = q["calibration_id"].get<std::int64_t>();
    EXPECT_TRUE(c == 0 || c == id) << q.dump();
    EXPECT_GE(c, last) << "calibration " << c << " after " << last;
    last = c;
  }

  // One point over the whole span holds both, and says so.
  const json one = history(d, from_ns, 1);
  ASSERT_TRUE(one.is_object() && one["points"].size() == 1) << one.dump();
  const json& p = one["points"][0];
  EXPECT_TRUE(p["calibration_id"].is_null()) << p.dump();
  EXPECT_EQ(p["calibration_ids"], json::array({0, id})) << p.dump();

  // plumbctl says it: calibration_id "0+ID" in the CSV, and in the table's CALIB column.
  auto csv = plumbctl(d, "history jy --from -1m --to now --points 1 --csv");
  ASSERT_EQ(csv.exit_code, 0) << csv.err;
  std::istringstream lines(csv.out);
  std::string header, row;
  ASSERT_TRUE(std::getline(lines, header) && std::getline(lines, row)) << csv.out;
  EXPECT_EQ(header.rfind("utc,utc_ns,sensor,calibration_id,", 0), 0u) << header;
  EXPECT_NE(row.find(",jy,0+" + std::to_string(id) + ","), std::string::npos) << csv.out;
  auto table = plumbctl(d, "history jy --from -1m --to now --points 1");
  ASSERT_EQ(table.exit_code, 0) << table.err;
  EXPECT_NE(table.out.find(" 0+" + std::to_string(id)), std::string::npos) << table.out;
}

}  // namespace
