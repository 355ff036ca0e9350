// SPDX-License-Identifier: Apache-2.0
// End to end, the field calibration of issue 11 through the socket: the real plumbsim playing
// the calibration rig (14 positions, one `next` per position on its stdin, its events on
// stdout), the real plumbd polling the sensor, the real plumbctl. One run of the rig, then in
// order: the rig itself (readings follow the platform, the job file holds every position);
// the session (start, 14 marks, stop); a job file refused because its groups do not match the
// marks (socket error and plumbctl exit code); add, show --json/--csv with the gates; solve on
// plumbd against the offline solve of the --csv output; apply --session --reprocess-from all
// (stored history re-corrected, calibration ids of old samples changed, reprocess-status
// done; rollups are not checked here: the run is shorter than a whole minute); and fresh samples
// corrected to the true tilt. Nothing is skipped.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "calib_rig.hpp"
#include "plumb/digest.hpp"
#include "plumb/model/gsi.hpp"
#include "plumb/storage/reader.hpp"
#include "plumb/time.hpp"
#include "process_util.hpp"
#include "rig.hpp"
#include "socket_client.hpp"
#include "tower_toml.hpp"

namespace {

using namespace plumb::testing;  // the support library (tests/support)
using namespace std::chrono_literals;

TEST(CalibEndToEnd, RigSessionSolveApplyRecoversTheMounting) {
  TempDir dir;
  // The shipped 14-position rig, made faster: the platform holds each position until `next`.
  std::ofstream(dir / "scenario.json")
      << fast_calib_scenario(std::string(PLUMB_SOURCE_DIR) + "/sim/scenarios/calib14.json").dump(2);
  std::ofstream(dir / "plumbd.toml") << calib_rig_config_toml(dir);
  CalibRigSim sim(dir);
  ASSERT_TRUE(sim.ready()) << sim.err();
  DaemonProcess daemon(dir, dir / "plumbd.toml");
  (void)wait_committed(dir / "plumbd.sock", 3, 60s);

  auto [st, out] = plumbctl(dir, "calib session start cal1 --label rig --json");
  ASSERT_EQ(st, 0) << out << read_file(dir / "ctl.err");
  const auto started = nlohmann::json::parse(out);
  ASSERT_TRUE(started["session"].is_number_integer()) << out;
  EXPECT_EQ(started["state"], "open");
  const std::string session_id = std::to_string(started["session"].get<std::int64_t>());

  const int n = 14;
  for (int k = 1; k <= n; ++k) {
    ASSERT_TRUE(sim.next());
    ASSERT_TRUE(sim.wait_observed(k, 60s)) << sim.out();
    auto [ms, mo] = plumbctl(dir, "calib session mark " + session_id + " --json");
    ASSERT_EQ(ms, 0) << mo << read_file(dir / "ctl.err");
    EXPECT_EQ(nlohmann::json::parse(mo)["mark"], k) << mo;
  }
  ASSERT_TRUE(wait_for_text(dir / "sim.out", "\"calibration\":\"done\"", 10s));
  const auto truth = nlohmann::json::parse(read_file(dir / "truth.json"));

  // The rig part: the job holds 14 positions x 6 pointings that model/'s parser reads, and
  // the daemon stored readings that follow the platform (raw x_deg/y_deg = the noise-free
  // sensor readings of the truth file, in each settled window, within the sensor noise).
  auto gsi = plumb::model::parse_gsi(read_file(dir / "job.gsi"));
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
      const std::string sim_out = read_file(dir / "sim.out");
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

  const std::string err_file = dir / "ctl.err";
  auto ctl_err = [&] { return read_file(err_file); };
  auto [ss, so] = plumbctl(dir, "calib session stop " + session_id + " --json");
  ASSERT_EQ(ss, 0) << so << ctl_err();
  EXPECT_EQ(nlohmann::json::parse(so)["marks"], n) << so;

  // Refused input: with the default 120 s gap the fast rig's block times make one group, the
  // session has 14 marks. The socket answers session_rejected (16) with the reason, plumbctl
  // exits 3 with it on stderr, and nothing is stored.
  const std::string job = read_file(dir / "job.gsi");
  const std::int64_t sid = started["session"].get<std::int64_t>();
  {
    auto chunk = request(dir / "plumbd.sock", "calib.session.upload",
                         {{"session", sid}, {"offset", 0}, {"data", plumb::base64_encode(job)}});
    ASSERT_TRUE(chunk && chunk->value("ok", false)) << (chunk ? chunk->dump() : "no reply");
    auto add = request(dir / "plumbd.sock", "calib.session.add",
                       {{"session", sid},
                        {"upload", (*chunk)["result"]["upload"]},
                        {"name", "job.gsi"},
                        {"length", job.size()},
                        {"sha256", plumb::sha256_hex(job)}});
    ASSERT_TRUE(add) << "no reply";
    ASSERT_FALSE(add->value("ok", true)) << add->dump();
    EXPECT_EQ((*add)["error"]["code"], 16) << add->dump();
    const std::string msg = (*add)["error"]["message"].get<std::string>();
    EXPECT_NE(msg.find("1 groups by its block times"), std::string::npos) << msg;
    EXPECT_NE(msg.find("14 marks"), std::string::npos) << msg;
    auto [rs, ro] = plumbctl(dir, "calib session add " + session_id + " '" + dir / "job.gsi" + "'");
    EXPECT_EQ(rs, 3) << ro << ctl_err();
    EXPECT_NE(ctl_err().find("must match one to one"), std::string::npos) << ctl_err();
    auto [ls, lo] = plumbctl(dir, "calib session show " + session_id + " --json");
    ASSERT_EQ(ls, 0) << lo << ctl_err();
    EXPECT_TRUE(nlohmann::json::parse(lo)["files"].empty()) << lo;
  }

  // Settled window 1.2 s before each mark, from the configuration ([calibration]
  // settled_window_s, docs/calibration.md §9): the rig holds a position settle_s + 6
  // pointings = 1.9 s before its `observed` event, and the mark comes after it. The
  // configured noise class and the default sigma limit are recorded with the file.
  auto [as, ao] = plumbctl(
      dir, "calib session add " + session_id + " '" + dir / "job.gsi" + "' --group-gap 1.5 --json");
  ASSERT_EQ(as, 0) << ao << ctl_err();
  {
    const auto added = nlohmann::json::parse(ao);
    EXPECT_EQ(added["grouping"], "file_times") << ao;
    auto options = added["file"]["options"];
    if (options.is_string()) options = nlohmann::json::parse(options.get<std::string>());
    EXPECT_DOUBLE_EQ(options.value("window_s", 0.0), 1.2) << ao;
    EXPECT_DOUBLE_EQ(options.value("sensor_noise_deg", 0.0), 0.008) << ao;
    EXPECT_DOUBLE_EQ(options.value("max_sigma_deg", 0.0), 0.01) << ao;
  }
  auto [hs, ho] = plumbctl(dir, "calib session show " + session_id + " --json");
  ASSERT_EQ(hs, 0) << ho << ctl_err();
  const auto shown = nlohmann::json::parse(ho);
  ASSERT_EQ(shown["table"]["positions"].size(), static_cast<std::size_t>(n)) << ho;
  for (const auto& p : shown["table"]["positions"]) {
    EXPECT_TRUE(p["usable"].get<bool>()) << p.dump();
    EXPECT_GE(p["n"].get<int>(), 5) << p.dump();
  }
  // The gates of show = the flags of the table's positions. The rig is set up as
  // docs/calibration.md §5 "Geometry" asks (prisms 1.0 m apart at 5 m, baselines 45 deg from
  // the sight, level sights), so every predicted geodetic sigma is below the 0.01 deg default
  // limit and sigma_above_limit must not be there. The one gate that fails is
  // face_disagreement: the seeded instrument noise gives one prism a face I/II distance
  // difference just above 3 sigma, the chance a 126-test session at 3 sigma runs (§5). calib
  // apply below overrides it by name, which is recorded.
  ASSERT_TRUE(shown["gates"].is_array()) << ho;
  std::set<std::string> gate_flags, table_flags;
  for (const auto& g : shown["gates"]) {
    gate_flags.insert(g["flag"].get<std::string>());
    EXPECT_FALSE(g["message"].get<std::string>().empty());
  }
  for (const auto& p : shown["table"]["positions"])
    for (const auto& f : p["flags"]) table_flags.insert(f.get<std::string>());
  EXPECT_EQ(gate_flags, table_flags);
  EXPECT_EQ(gate_flags, std::set<std::string>{"face_disagreement"}) << shown["gates"].dump();
  for (const auto& p : shown["table"]["positions"]) {
    EXPECT_LT(std::max(p["geodetic_pitch_sigma_deg"].get<double>(),
                       p["geodetic_roll_sigma_deg"].get<double>()),
              0.01)
        << p.dump();
  }
  std::string overrides;
  for (const auto& f : gate_flags) overrides += " --override " + f;
  ASSERT_TRUE(shown["solve_csv"].is_string()) << ho;
  auto [cs, co] = plumbctl(dir, "calib session show " + session_id + " --csv");
  ASSERT_EQ(cs, 0) << co << ctl_err();
  EXPECT_EQ(co, shown["solve_csv"].get<std::string>());
  std::ofstream(dir / "pairs.csv") << co;

  auto [vs, vo] = plumbctl(dir, "calib solve --sensor cal1 --session " + session_id + " --json");
  ASSERT_EQ(vs, 0) << vo << ctl_err();
  const auto rep = nlohmann::json::parse(vo);
  ASSERT_EQ(rep["sessions"].size(), 1u) << vo;
  EXPECT_EQ(rep["sessions"][0]["session"], sid);
  // Both paths: the offline solve of `show --csv` gives the same estimates (the CSV holds 9
  // decimals of a degree, so they agree to far better than 1e-6 deg).
  auto [fs, fo] = plumbctl(dir, "calib solve '" + dir / "pairs.csv" + "' --json");
  ASSERT_EQ(fs, 0) << fo << ctl_err();
  const auto off = nlohmann::json::parse(fo);
  for (const char* k :
       {"yaw_deg", "yaw_se_deg", "offset_pitch_deg", "offset_roll_deg", "offset_pitch_se_deg",
        "offset_roll_se_deg", "offset_x_deg", "offset_y_deg"})
    EXPECT_NEAR(off["mounting"][k].get<double>(), rep["mounting"][k].get<double>(), 1e-6) << k;
  for (const char* ax : {"pitch", "roll"})
    EXPECT_NEAR(off["additive"][ax]["mean_deg"].get<double>(),
                rep["additive"][ax]["mean_deg"].get<double>(), 1e-6)
        << ax;
  EXPECT_EQ(off["recommended"], rep["recommended"]);

  const auto& m = rep["mounting"];
  const auto& e = truth["expected"];
  ASSERT_TRUE(m["yaw_estimable"].get<bool>()) << m.dump();
  for (const auto& [est, se, tr] : {std::tuple{"yaw_deg", "yaw_se_deg", "yaw_deg"},
                                    {"offset_pitch_deg", "offset_pitch_se_deg", "offset_pitch_deg"},
                                    {"offset_roll_deg", "offset_roll_se_deg", "offset_roll_deg"}}) {
    ASSERT_TRUE(m[est].is_number() && m[se].is_number() && e[tr].is_number())
        << m.dump() << e.dump();
    const double v = m[est].get<double>(), s = m[se].get<double>(), t = e[tr].get<double>();
    std::fprintf(stderr, "calib e2e: %s = %.5f +- %.5f (truth %.5f, |d| = %.2f SE)\n", est, v, s, t,
                 std::fabs(v - t) / s);
    EXPECT_GT(s, 0.0) << est;
    EXPECT_LE(std::fabs(v - t), 3 * s) << est;
  }

  // Each position's settled window: the stored corrected tilt before and after the reprocess.
  std::vector<std::pair<std::int64_t, std::int64_t>> windows;
  for (const auto& p : shown["table"]["positions"])
    windows.emplace_back(p["window_start_utc_ns"].get<std::int64_t>(),
                         p["window_end_utc_ns"].get<std::int64_t>());
  struct Mean {
    double xt = 0, yt = 0;
    int n = 0;
    std::map<std::int64_t, int> ids;  // calibration id -> samples
  };
  auto window_means = [&] {
    std::vector<Mean> means(windows.size());
    auto reader = plumb::storage::Reader::open(dir / "state/plumb.db");
    EXPECT_TRUE(reader);
    if (!reader) return means;
    auto all = reader->samples("cal1", windows.front().first, windows.back().second + 1);
    EXPECT_TRUE(all);
    if (!all) return means;
    for (std::size_t k = 0; k < windows.size(); ++k)
      for (const auto& s : *all) {
        const auto t = s.sample.time.utc_ns;
        if (t < windows[k].first || t > windows[k].second) continue;
        means[k].ids[s.sample.corrected ? s.sample.corrected->calibration_id : -1]++;
        if (!s.sample.corrected) continue;
        means[k].xt += s.sample.corrected->xt_deg;
        means[k].yt += s.sample.corrected->yt_deg;
        ++means[k].n;
      }
    for (auto& x : means) {
      if (x.n > 0) {
        x.xt /= x.n;
        x.yt /= x.n;
      }
    }
    return means;
  };
  const auto before = window_means();

  // Apply with a reprocess of all stored samples; follow the job with reprocess-status.
  // Without the overrides calib apply refuses the failed gates (exit 3) and stores nothing.
  auto [rs0, ro0] = plumbctl(dir, "calib apply cal1 --session " + session_id + " --model mounting");
  EXPECT_EQ(rs0, 3) << ro0 << ctl_err();
  EXPECT_NE(ctl_err().find("quality gates fail"), std::string::npos) << ctl_err();
  auto [ps, po] = plumbctl(dir, "calib apply cal1 --session " + session_id + overrides +
                                    " --model mounting --reprocess-from all --no-wait --json");
  ASSERT_EQ(ps, 0) << po << ctl_err();
  const auto applied_reply = nlohmann::json::parse(po);
  const std::int64_t cal_id = applied_reply["calibration_id"].get<std::int64_t>();
  ASSERT_TRUE(applied_reply["reprocess"].is_object()) << po;
  const std::int64_t job_id = applied_reply["reprocess"]["job"].get<std::int64_t>();
  const std::int64_t applied = applied_reply["reprocess"]["to_utc_ns"].get<std::int64_t>();
  EXPECT_GT(applied_reply["reprocess"]["total"].get<std::int64_t>(), 0) << po;
  std::string job_state;
  nlohmann::json job_row = nlohmann::json::object();
  std::string status_out;
  const auto job_end = std::chrono::steady_clock::now() + 120s;
  while (std::chrono::steady_clock::now() < job_end && job_state != "done" &&
         job_state != "failed") {
    auto [rs, ro] = plumbctl(dir, "calib reprocess-status cal1 --json");
    ASSERT_EQ(rs, 0) << ro << ctl_err();
    status_out = ro;
    const auto status = nlohmann::json::parse(ro);  // kept: a range-for over parse()[..] dangles
    for (const auto& j : status["jobs"])
      if (j["job"] == job_id) job_row = j;
    job_state = job_row.value("state", "");
    if (job_state != "done") std::this_thread::sleep_for(200ms);
  }
  ASSERT_EQ(job_state, "done") << po << "\n" << status_out;
  EXPECT_EQ(job_row["done"], job_row["total"]) << job_row.dump();
  EXPECT_DOUBLE_EQ(job_row["fraction"].get<double>(), 1.0);

  // After: every sample of the windows carries the new calibration (none did before), and its
  // corrected tilt is the platform's true axis tilt. Tolerance per axis: 3 x the estimate's
  // error at that tilt (offset SE + |tilt| x yaw SE in rad), plus 0.003 deg for the window mean
  // (>= 5 readings of 0.002 deg noise: 3 sigma <= 0.0027) and the 0.001 deg counts.
  const auto after = window_means();
  const double se_off =
      std::max(m["offset_pitch_se_deg"].get<double>(), m["offset_roll_se_deg"].get<double>());
  const double se_yaw_rad = m["yaw_se_deg"].get<double>() * 3.14159265358979 / 180.0;
  for (std::size_t k = 0; k < windows.size(); ++k) {
    SCOPED_TRACE("position " + std::to_string(k + 1));
    const auto& p = truth["positions"][k];
    const double tx = p["x_deg"].get<double>(), ty = p["y_deg"].get<double>();
    const double tilt = std::hypot(tx, ty);
    const double tol = 3 * (se_off + tilt * se_yaw_rad) + 0.003;
    ASSERT_GE(after[k].n, 5);
    EXPECT_EQ(after[k].ids.size(), 1u);
    EXPECT_EQ(after[k].ids.count(cal_id), 1u);
    EXPECT_EQ(before[k].ids.count(cal_id), 0u);
    EXPECT_NEAR(after[k].xt, tx, tol);
    EXPECT_NEAR(after[k].yt, ty, tol);
    // Before, the uncalibrated (or nominal) values were off by the mounting: 0.21/-0.14 deg
    // offsets and 1.8 deg of yaw, far beyond the tolerance.
    if (before[k].n > 0) {
      EXPECT_GT(std::hypot(before[k].xt - tx, before[k].yt - ty), 0.1)
          << before[k].xt << " " << before[k].yt;
    }
    if (k == 0)
      std::fprintf(stderr, "calib e2e: position 1 xt %.4f -> %.4f, truth %.4f (tol %.4f)\n",
                   before[k].xt, after[k].xt, tx, tol);
  }

  // New corrected samples: the platform holds position 14, so xt/yt = its axis tilts.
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
    if (fresh.size() < 10) std::this_thread::sleep_for(200ms);
  }
  ASSERT_GE(fresh.size(), 10u);
  double xt = 0, yt = 0;
  for (const auto& s : fresh) {
    EXPECT_EQ(s.sample.corrected->calibration_id, cal_id);
    xt += s.sample.corrected->xt_deg;
    yt += s.sample.corrected->yt_deg;
  }
  const double lt = std::hypot(last["x_deg"].get<double>(), last["y_deg"].get<double>());
  const double ltol = 3 * (se_off + lt * se_yaw_rad) + 0.003;
  EXPECT_NEAR(xt / static_cast<double>(fresh.size()), last["x_deg"].get<double>(), ltol);
  EXPECT_NEAR(yt / static_cast<double>(fresh.size()), last["y_deg"].get<double>(), ltol);
  sim.close_control();
}

}  // namespace
