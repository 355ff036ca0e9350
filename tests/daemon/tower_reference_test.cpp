// SPDX-License-Identifier: Apache-2.0
// The tower's change since a reference epoch end to end (docs/conventions.md §5,
// docs/protocol.md "Tower reference epochs"): plumbsim, the real plumbd and plumbctl.
#include <grp.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <numbers>
#include <string>

#include "daemon_fixture.hpp"
#include "plumb/protocol/protocol.hpp"
#include "plumb/time.hpp"
#include "wait.hpp"

namespace {

using namespace std::chrono_literals;
using nlohmann::json;
using plumb::testing::Daemon;
using plumb::testing::one_bus_scenario_json;
using plumb::testing::request;

using plumb::testing::eventually;  // every 100 ms, for at most 60 s

json call(const Daemon& d, const std::string& method, const json& params = json::object()) {
  auto r = request(d.socket(), method, params, 15s);
  return r ? *r : json{{"ok", false}, {"error", {{"code", -1}}}};
}

// The tower reply once every level has a fresh reading.
json tower_now(const Daemon& d, const json& params = json::object()) {
  json t;
  EXPECT_TRUE(eventually([&] {
    t = call(d, "tower", params);
    return t.value("ok", false) || t["error"].value("code", 0) != 13;  // 13: unavailable
  }));
  return t;
}

struct Ctl {
  int status = -1;
  std::string out, err;
};
Ctl plumbctl(const Daemon& d, const std::string& args) {
  const std::string out = d.dir() / "ctl.out", err = d.dir() / "ctl.err";
  const std::string cmd = "'" + std::string(PLUMBCTL_PATH) + "' " + args + " --socket '" +
                          d.socket() + "' > '" + out + "' 2> '" + err + "'";
  const int st = std::system(cmd.c_str());
  return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, plumb::testing::read_file(out),
          plumb::testing::read_file(err)};
}

double rad(double deg) { return deg * std::numbers::pi / 180.0; }

int reference_events(const Daemon& d) {
  auto e = call(d, "events", {{"kinds", {"tower_reference"}}});
  return e.value("ok", false) ? static_cast<int>(e["result"]["events"].size()) : -1;
}

// The parameters (protocol.hpp): "since" a time or "reference", set_reference's time.
TEST(TowerReference, ParsesSinceAndReferenceTimes) {
  namespace p = plumb::protocol;
  constexpr std::int64_t kNow = 1'800'000'000'000'000'000;
  auto parse = [&](const json& params, const char* method) {
    return p::parse_request(json{{"method", method}, {"params", params}}.dump(), kNow);
  };
  auto plain = parse(json::object(), "tower");
  ASSERT_TRUE(plain);
  EXPECT_FALSE(plain->since_reference || plain->since_utc_ns);
  auto ref = parse({{"since", "reference"}}, "tower");
  ASSERT_TRUE(ref);
  EXPECT_TRUE(ref->since_reference);
  auto at = parse({{"since", kNow - 5}}, "tower");
  ASSERT_TRUE(at);
  EXPECT_EQ(at->since_utc_ns, kNow - 5);
  for (const json& bad : {json("soon"), json(1.5), json(-1)}) {
    auto r = parse({{"since", bad}}, "tower");
    ASSERT_FALSE(r) << bad;
    EXPECT_EQ(r.error().code, p::ErrorCode::invalid_params);
  }
  auto hist = parse(json::object(), "tower.history");
  ASSERT_TRUE(hist);
  EXPECT_TRUE(hist->since_reference);  // the default
  EXPECT_EQ(hist->to_utc_ns - hist->from_utc_ns, 86'400 * plumb::kNsPerS);
  EXPECT_FALSE(parse({{"from_utc_ns", 9}, {"to_utc_ns", 9}}, "tower.history"));
  auto now = parse(json::object(), "tower.set_reference");
  ASSERT_TRUE(now);
  EXPECT_FALSE(now->at_utc_ns);
  auto past = parse({{"utc_ns", kNow - 60}}, "tower.set_reference");
  ASSERT_TRUE(past);
  EXPECT_EQ(past->at_utc_ns, kNow - 60);
  auto future = parse({{"utc_ns", kNow + 1}}, "tower.set_reference");
  ASSERT_FALSE(future);
  EXPECT_EQ(future.error().code, p::ErrorCode::invalid_params);
  EXPECT_EQ(p::access_of(p::Method::tower_set_reference), p::Access::change);
  EXPECT_EQ(p::access_of(p::Method::tower_history), p::Access::read);
}

// No reference yet, set one (an event), ~zero change right after, bad times refused, and
// the reference survives a restart of plumbd; tower.history reports against it.
TEST(TowerReference, SetSinceReferenceSurvivesRestart) {
  Daemon d("");
  ASSERT_TRUE(d.ready()) << d.log();
  ASSERT_TRUE(tower_now(d).value("ok", false)) << d.log();

  auto none = call(d, "tower", {{"since", "reference"}});
  ASSERT_FALSE(none.value("ok", true));
  EXPECT_EQ(none["error"]["code"], 7) << none.dump();
  EXPECT_NE(none["error"]["message"].get<std::string>().find("no reference epoch"),
            std::string::npos);
  auto none_ctl = plumbctl(d, "tower --since reference");
  EXPECT_EQ(none_ctl.status, 2);
  EXPECT_NE(none_ctl.err.find("set-reference"), std::string::npos) << none_ctl.err;

  // Bad times: not a time (plumbctl), in the future, far from any stored tower values.
  auto bad = plumbctl(d, "tower set-reference yesterday");
  EXPECT_EQ(bad.status, 2);
  EXPECT_NE(bad.err.find("time 'yesterday'"), std::string::npos) << bad.err;
  EXPECT_EQ(plumbctl(d, "tower --since soon").status, 2);
  const std::int64_t now = plumb::utc_ns();
  auto future = call(d, "tower.set_reference", {{"utc_ns", now + 3600 * plumb::kNsPerS}});
  EXPECT_EQ(future["error"]["code"], 4) << future.dump();
  EXPECT_NE(future.dump().find("in the future"), std::string::npos);
  auto far = call(d, "tower.set_reference", {{"utc_ns", now - 7200 * plumb::kNsPerS}});
  EXPECT_EQ(far["error"]["code"], 7) << far.dump();
  EXPECT_NE(far.dump().find("within 600 s"), std::string::npos) << far.dump();
  EXPECT_EQ(reference_events(d), 0);

  auto set = plumbctl(d, "tower set-reference --json");
  ASSERT_EQ(set.status, 0) << set.err;
  const json ref = json::parse(set.out);
  ASSERT_TRUE(ref["reference_id"].is_number_integer()) << set.out;
  EXPECT_EQ(ref["base"], "fixed");
  ASSERT_EQ(ref["levels"].size(), 1u);
  EXPECT_EQ(ref["levels"][0]["level"], "L1");
  EXPECT_EQ(reference_events(d), 1);  // committed at once: no durability window to wait out

  // Right after: the tilt has not changed (the sensor is still; its noise is 0.001 deg).
  auto since = call(d, "tower", {{"since", "reference"}});
  ASSERT_TRUE(since.value("ok", false)) << since.dump();
  const auto& res = since["result"];
  EXPECT_EQ(res["since"]["reference_id"], ref["reference_id"]);
  EXPECT_EQ(res["since"]["values_utc_ns"], ref["values_utc_ns"]);
  EXPECT_EQ(res["change"]["base"], "fixed");
  ASSERT_EQ(res["change"]["levels"].size(), 1u);
  EXPECT_LT(std::fabs(res["change"]["levels"][0]["dxt_deg"].get<double>()), 0.006) << res.dump();
  EXPECT_LT(std::fabs(res["change"]["levels"][0]["dyt_deg"].get<double>()), 0.006) << res.dump();
  EXPECT_LT(std::fabs(res["change"]["top"]["dx_t_m"].get<double>()), 0.003) << res.dump();
  auto text = plumbctl(d, "tower --since reference");
  EXPECT_EQ(text.status, 0) << text.err;
  EXPECT_NE(text.out.find("top displacement change"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("(base fixed)"), std::string::npos) << text.out;

  ASSERT_TRUE(d.restart()) << d.log();
  auto after = tower_now(d, {{"since", "reference"}});
  ASSERT_TRUE(after.value("ok", false)) << after.dump();
  EXPECT_EQ(after["result"]["since"]["reference_id"], ref["reference_id"]);
  EXPECT_EQ(after["result"]["since"]["set_by"], ref["set_by"]);
  EXPECT_EQ(reference_events(d), 1);

  // The per-minute stored values against the reference: the reference's own minute is there.
  // Buckets of 36 ms, so that the bucket of the reference's values holds them alone (the
  // restarted daemon stores tower values at once, often within a 3.6 s bucket of them, and
  // since issue 13 an unsynchronised clock's clock_sync event at start commits them at once).
  auto hist = plumbctl(d, "tower history --from -1h --points 100000 --json");
  ASSERT_EQ(hist.status, 0) << hist.err;
  const json h = json::parse(hist.out);
  ASSERT_FALSE(h["points"].empty()) << hist.out;
  EXPECT_EQ(h["base"], "fixed");
  EXPECT_EQ(h["since"]["reference_id"], ref["reference_id"]);
  bool found = false;
  for (const auto& p : h["points"]) {
    ASSERT_EQ(p["levels"].size(), 1u);
    EXPECT_TRUE(p["top_change"]["dn_m"].is_number());
    if (p["utc_ns"].get<std::int64_t>() <= ref["values_utc_ns"].get<std::int64_t>() &&
        ref["values_utc_ns"].get<std::int64_t>() <
            p["utc_ns"].get<std::int64_t>() + h["step_ns"].get<std::int64_t>()) {
      found = true;
      EXPECT_NEAR(p["levels"][0]["dxt_deg"].get<double>(), 0.0, 1e-9);  // itself
    }
  }
  EXPECT_TRUE(found) << hist.out;
}

// The sensor's lean drifts at a known rate (plumbsim): the change since the reference is
// that rate times the time between the two epochs, and the top moves as the trapezoid of
// conventions.md §5 says (one level at 10 m, top at 30 m, fixed base: d_top = 25 m * t).
TEST(TowerReference, ChangeFollowsAKnownDrift) {
  constexpr double kDriftX = 36.0, kDriftY = -18.0;  // deg per hour: 0.01 and -0.005 deg/s
  const std::string scenario = one_bus_scenario_json(12, R"(
      {"id": "jy", "preset": "jingyan-tll90s", "address": 1,
       "tilt": {"x_deg": 0.05, "y_deg": -0.03, "drift_x_deg_per_h": 36.0,
                "drift_y_deg_per_h": -18.0}, "noise_deg": 0.0005})");
  Daemon d("", {}, scenario);
  ASSERT_TRUE(d.ready()) << d.log();
  ASSERT_TRUE(tower_now(d).value("ok", false)) << d.log();
  auto set = call(d, "tower.set_reference");
  ASSERT_TRUE(set.value("ok", false)) << set.dump();
  const std::int64_t ref_ns = set["result"]["values_utc_ns"].get<std::int64_t>();

  json t;
  ASSERT_TRUE(eventually([&] {
    t = call(d, "tower", {{"since", "reference"}});
    return t.value("ok", false) &&
           t["result"]["utc_ns"].get<std::int64_t>() - ref_ns >= 4 * plumb::kNsPerS;
  })) << t.dump();
  const auto& res = t["result"];
  const double dt_h =
      static_cast<double>(res["utc_ns"].get<std::int64_t>() - ref_ns) / (3600.0 * plumb::kNsPerS);
  const auto& l = res["change"]["levels"][0];
  const double dxt = l["dxt_deg"].get<double>(), dyt = l["dyt_deg"].get<double>();
  // The measured values, in the XML report (--gtest_output=xml).
  RecordProperty("dt_s", std::to_string(dt_h * 3600.0));
  RecordProperty("dxt_deg", std::to_string(dxt) + " expected " + std::to_string(kDriftX * dt_h));
  RecordProperty("dyt_deg", std::to_string(dyt) + " expected " + std::to_string(kDriftY * dt_h));
  RecordProperty("top_dx_t_mm",
                 std::to_string(res["change"]["top"]["dx_t_m"].get<double>() * 1000.0));
  // JingYan readings are quantised to 0.001 deg; noise 0.0005 deg per reading.
  EXPECT_NEAR(dxt, kDriftX * dt_h, 0.004) << res.dump();
  EXPECT_NEAR(dyt, kDriftY * dt_h, 0.004) << res.dump();
  // Small angles: t_T = -(X_T, Y_T) in radians to 1e-5 relative at 0.2 deg.
  const auto& top = res["change"]["top"];
  EXPECT_NEAR(top["dx_t_m"].get<double>(), -25.0 * rad(dxt), 1e-5) << res.dump();
  EXPECT_NEAR(top["dy_t_m"].get<double>(), -25.0 * rad(dyt), 1e-5) << res.dump();
  EXPECT_NEAR(top["dn_m"].get<double>(), top["dx_t_m"].get<double>(), 1e-12);  // A_T = 0
  EXPECT_NEAR(top["de_m"].get<double>(), top["dy_t_m"].get<double>(), 1e-12);

  // Since a time: the stored values nearest it (here the reference's own), unstored.
  auto at = call(d, "tower", {{"since", ref_ns + 2 * plumb::kNsPerS}});
  ASSERT_TRUE(at.value("ok", false)) << at.dump();
  EXPECT_TRUE(at["result"]["since"]["reference_id"].is_null());
  EXPECT_EQ(at["result"]["since"]["values_utc_ns"], ref_ns);
  EXPECT_GT(at["result"]["change"]["levels"][0]["dxt_deg"].get<double>(), 0.5 * kDriftX * dt_h);
}

// Setting the reference is an admin change: a member of the read group is refused and told
// so, and may still read the change.
TEST(TowerReference, ReadersCannotSetTheReference) {
  if (geteuid() != 0) GTEST_SKIP() << "needs root to act as another user";
  constexpr gid_t kNogroup = 65534;
  if (getgrgid(kNogroup) == nullptr) GTEST_SKIP() << "no group 65534";
  const std::string nogroup = getgrgid(kNogroup)->gr_name;
  Daemon d("read_group = \"" + nogroup + "\"\nadmin_group = \"root\"\n");
  ASSERT_TRUE(d.ready()) << d.log();
  ASSERT_TRUE(tower_now(d).value("ok", false)) << d.log();
  const pid_t pid = fork();
  if (pid == 0) {
    if (setgroups(0, nullptr) != 0 || setgid(kNogroup) != 0 || setuid(65534) != 0) _exit(90);
    auto set = request(d.socket(), "tower.set_reference", json::object(), 10s);
    if (!set) _exit(91);
    if (set->value("ok", true) || (*set)["error"].value("code", 0) != 6) _exit(92);
    auto read = request(d.socket(), "tower", {{"since", "reference"}}, 10s);
    if (!read) _exit(93);
    // Allowed to ask (no reference is set: not_found, not permission_denied).
    _exit((*read)["error"].value("code", 0) == 7 ? 0 : 94);
  }
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << "see the child's exit codes; log:\n" << d.log();
  EXPECT_EQ(reference_events(d), 0);
}

}  // namespace
