// SPDX-License-Identifier: Apache-2.0
// Issue 13, errors and behaviour, with the real plumbd, plumbsim and plumbctl: a refused
// reload is answered with its FILE:LINE problem, stored and shown by status; calib rollback
// walks the history (--to ID, --to none); status exits 0/1/2; a missing socket group is
// warned about and named to the user it keeps out; events --kind names a bad kind; boots have
// their own kind; probe --sensor maps and corrects as plumbd does.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "daemon_fixture.hpp"
#include "wait.hpp"

namespace {

using json = nlohmann::json;
using plumb::testing::Daemon;
using namespace std::chrono_literals;

struct Ctl {
  int rc = -1;
  std::string out;
  std::string err;
};

// plumbctl ARGS (shell words), with --socket unless socket is false; `prefix` runs it under
// another program (setpriv).
Ctl plumbctl(const Daemon& d, const std::string& args, bool socket = true,
             const std::string& prefix = "") {
  const std::string out = d.dir() / "ctl.out", err = d.dir() / "ctl.err";
  std::string cmd = prefix + "'" + std::string(PLUMBCTL_PATH) + "' " + args;
  if (socket) cmd += " --socket '" + d.socket() + "'";
  cmd += " > '" + out + "' 2> '" + err + "'";
  const int st = std::system(cmd.c_str());
  return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, plumb::testing::read_file(out),
          plumb::testing::read_file(err)};
}

template <class F>
bool eventually(F&& f, std::chrono::seconds limit = 20s) {
  return plumb::testing::eventually(f, limit);
}

int line_of(const std::string& text, const std::string& needle) {
  const auto p = text.find(needle);
  return p == std::string::npos ? -1
                                : 1 + static_cast<int>(std::count(
                                          text.begin(), text.begin() + static_cast<long>(p), '\n'));
}

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const auto p = text.find(from);
  if (p != std::string::npos) text.replace(p, from.size(), to);
  return text;
}

TEST(Technician, RefusedReloadIsAnsweredStoredAndShown) {
  Daemon d("");
  ASSERT_TRUE(d.ready()) << d.log();
  const std::string path = d.dir() / "plumbd.toml";
  const std::string good = plumb::testing::read_file(path);
  const int line = line_of(good, "baud = 115200");
  ASSERT_GT(line, 0);
  std::ofstream(path) << replaced(good, "baud = 115200", "baud = \"9600\"");

  const std::string where = path + ":" + std::to_string(line) + ": key 'bus[0].baud': ";
  auto r = plumbctl(d, "reload");
  EXPECT_EQ(r.rc, 3) << r.out << r.err;
  EXPECT_NE(r.err.find("reload refused"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(where + "expected an integer in [1200, 4000000], got a string"),
            std::string::npos)
      << r.err;
  auto rj = plumbctl(d, "reload --json");
  EXPECT_EQ(rj.rc, 3);
  const json out = json::parse(rj.out, nullptr, false);
  ASSERT_TRUE(out.is_object()) << rj.out;
  EXPECT_EQ(out["applied"], false);
  EXPECT_EQ(out["error"]["key"], "bus[0].baud");
  EXPECT_EQ(out["error"]["line"], line);
  EXPECT_EQ(out["error"]["file"], path);

  // Stored as a reload event with the refusal.
  std::string detail;
  EXPECT_TRUE(eventually([&] {
    auto e = plumbctl(d, "events --kind reload --json");
    const json j = json::parse(e.out, nullptr, false);
    if (!j.is_object()) return false;
    for (const auto& ev : j["events"]) {
      if (ev.value("stored", false)) detail = ev.value("detail", "");
    }
    return !detail.empty();
  }));
  EXPECT_EQ(detail.rfind("refused: " + where, 0), 0u) << detail;

  // status shows it (text and JSON), the daemon still polls on the old configuration.
  auto st = plumbctl(d, "status");
  EXPECT_NE(st.out.find("REFUSED"), std::string::npos) << st.out;
  EXPECT_NE(st.out.find(where), std::string::npos) << st.out;
  const json sj = json::parse(plumbctl(d, "status --json").out, nullptr, false);
  ASSERT_TRUE(sj.is_object());
  EXPECT_EQ(sj["last_reload"]["applied"], false);
  EXPECT_EQ(sj["last_reload"]["errors"].size(), 1u);

  std::ofstream(path) << good;
  auto ok = plumbctl(d, "reload");
  EXPECT_EQ(ok.rc, 0) << ok.err;
  EXPECT_NE(ok.out.find("configuration reloaded from " + path), std::string::npos) << ok.out;
  const json after = json::parse(plumbctl(d, "status --json").out, nullptr, false);
  EXPECT_EQ(after["last_reload"]["applied"], true);
  EXPECT_TRUE(after["last_reload"]["error"].is_null());
}

TEST(Technician, EventKindTypoIsNamedAndBootsHaveTheirOwnKind) {
  Daemon d("");
  ASSERT_TRUE(d.ready()) << d.log();
  auto bad = plumbctl(d, "events --kind relaod");
  EXPECT_EQ(bad.rc, 2);
  EXPECT_NE(bad.err.find("unknown event kind 'relaod'; valid kinds: sensor_state, "),
            std::string::npos)
      << bad.err;
  EXPECT_NE(bad.err.find("reload"), std::string::npos);
  std::string boot;
  EXPECT_TRUE(eventually([&] {
    const json j = json::parse(plumbctl(d, "events --kind boot --json").out, nullptr, false);
    if (!j.is_object() || j["events"].empty()) return false;
    boot = j["events"][0].value("detail", "");
    return true;
  }));
  EXPECT_EQ(boot.rfind("boot ", 0), 0u) << boot;
  const json cycles = json::parse(plumbctl(d, "events --kind power_cycle --json").out);
  EXPECT_TRUE(cycles["events"].empty()) << cycles.dump();  // no power switch here
}

std::string calibration_file(const Daemon& d, const std::string& name, double pitch_deg) {
  const std::string f = d.dir() / (name + ".json");
  std::ofstream(f) << json{{"model", "additive"},
                           {"parameters",
                            {{{"name", "pitch_correction_deg"}, {"value", pitch_deg}},
                             {{"name", "roll_correction_deg"}, {"value", 0.0}}}}}
                          .dump();
  return f;
}

std::int64_t rollback(const Daemon& d, const std::string& args, int* rc = nullptr) {
  auto r = plumbctl(d, "calib rollback jy " + args + " --json");
  if (rc != nullptr) *rc = r.rc;
  const json j = json::parse(r.out, nullptr, false);
  return j.is_object() ? j.value("calibration_id", std::int64_t{-1}) : -1;
}

TEST(Technician, RollbackWalksTheHistory) {
  Daemon d("");
  ASSERT_TRUE(d.ready()) << d.log();
  std::vector<std::int64_t> ids;
  for (int i = 1; i <= 3; ++i) {
    auto a = plumbctl(d, "calib apply jy --file '" +
                             calibration_file(d, "c" + std::to_string(i), 0.01 * i) + "' --json");
    ASSERT_EQ(a.rc, 0) << a.err;
    ids.push_back(json::parse(a.out)["calibration_id"].get<std::int64_t>());
  }
  EXPECT_EQ(rollback(d, ""), ids[1]);
  EXPECT_EQ(rollback(d, ""), ids[0]);  // one further back, not a toggle to ids[2]
  int rc = 0;
  EXPECT_EQ(rollback(d, "", &rc), -1);
  EXPECT_EQ(rc, 2);
  EXPECT_NE(plumbctl(d, "calib rollback jy").err.find("nothing earlier"), std::string::npos);
  EXPECT_EQ(rollback(d, "--to " + std::to_string(ids[2])), ids[2]);
  auto none = plumbctl(d, "calib rollback jy --to none");
  EXPECT_EQ(none.rc, 0) << none.err;
  EXPECT_NE(none.out.find("rolled back to no calibration"), std::string::npos) << none.out;
  EXPECT_EQ(plumbctl(d, "calib rollback jy --to 999").rc, 2);
  EXPECT_EQ(plumbctl(d, "calib rollback jy --to latest").rc, 2);
  // The samples follow: none now.
  EXPECT_TRUE(eventually([&] {
    const json l = json::parse(plumbctl(d, "latest jy --json").out, nullptr, false);
    return l.is_object() && !l["samples"].empty() && l["samples"][0]["calibration_id"] == 0;
  }));
  // Every step is an activation: 3 applies, 2 steps back, --to, --to none.
  const json h = json::parse(plumbctl(d, "calib history jy --json").out);
  const auto& acts = h["sensors"][0]["activations"];
  ASSERT_EQ(acts.size(), 7u) << h.dump();
  EXPECT_EQ(acts[3]["reason"], "rollback");
  EXPECT_EQ(acts[5]["reason"], "rollback to " + std::to_string(ids[2]));
  EXPECT_EQ(acts[6]["reason"], "rollback to none");
  EXPECT_EQ(acts[6]["calibration_id"], 0);
}

TEST(Technician, StatusExitCodesFollowTheSensors) {
  {
    Daemon d("");
    ASSERT_TRUE(d.ready()) << d.log();
    EXPECT_TRUE(eventually([&] { return plumbctl(d, "status").rc == 0; }));
    EXPECT_EQ(plumbctl(d, "status --json").rc, 0);
  }
  // The sensor stops answering after 2 s for good: degraded, then faulted (exit 2).
  std::string scenario = plumb::testing::kScenario;
  scenario = replaced(scenario, "\"noise_deg\": 0.001}",
                      "\"noise_deg\": 0.001, \"faults\": [{\"kind\": \"no_reply\", \"start_s\": 2, "
                      "\"duration_s\": 3600}]}");
  ASSERT_NE(scenario.find("no_reply"), std::string::npos);
  Daemon d("", {}, scenario);
  ASSERT_TRUE(d.ready()) << d.log();
  Ctl st;
  EXPECT_TRUE(eventually(
      [&] {
        st = plumbctl(d, "status");
        return st.rc == 2;
      },
      30s))
      << st.out;
  EXPECT_NE(st.out.find("1 faulted"), std::string::npos) << st.out;
  EXPECT_EQ(plumbctl(d, "status --json").rc, 2);
}

TEST(Technician, MissingSocketGroupIsWarnedAndNamedToOutsiders) {
  Daemon d("read_group = \"plumb-nosuch-13\"\nadmin_group = \"plumb-nosuch-13a\"\n");
  ASSERT_TRUE(d.ready()) << d.log();
  EXPECT_NE(d.log().find("socket.read_group 'plumb-nosuch-13' does not exist"), std::string::npos)
      << d.log();
  auto st = plumbctl(d, "status");
  EXPECT_NE(st.out.find("warning: socket.read_group 'plumb-nosuch-13' does not exist"),
            std::string::npos)
      << st.out;
  const json sj = json::parse(plumbctl(d, "status --json").out);
  EXPECT_EQ(sj["warnings"].size(), 2u);
  const json note = json::parse(plumb::testing::read_file(d.socket() + ".access"));
  EXPECT_EQ(note["read_group"], "plumb-nosuch-13");
  EXPECT_EQ(note["read_group_exists"], false);
  if (geteuid() != 0 || !std::filesystem::exists("/usr/bin/setpriv")) {
    GTEST_SKIP() << "needs root and setpriv to connect as an outsider";
  }
  // An outsider (nobody) is kept out by the socket's mode: told the configured group, never
  // the socket file's fallback group (root).
  auto out =
      plumbctl(d, "status", true, "/usr/bin/setpriv --reuid=65534 --regid=65534 --clear-groups ");
  EXPECT_EQ(out.rc, 6) << out.err;
  EXPECT_NE(out.err.find("socket.read_group 'plumb-nosuch-13' does not exist"), std::string::npos)
      << out.err;
  EXPECT_EQ(out.err.find("'root'"), std::string::npos) << out.err;
}

TEST(Technician, ProbeSensorMapsAndCorrectsAsTheDaemon) {
  Daemon d("");
  ASSERT_TRUE(d.ready()) << d.log();
  auto a = plumbctl(d, "calib apply jy --file '" + calibration_file(d, "probe", 0.2) + "' --json");
  ASSERT_EQ(a.rc, 0) << a.err;
  const auto cal_id = json::parse(a.out)["calibration_id"].get<std::int64_t>();
  ASSERT_EQ(d.stop(), 0);  // the probe takes the port: plumbd must have let it go
  // Swapped and negated axes: X = -dev_y, Y = +dev_x (docs/conventions.md §4).
  const std::string config = d.dir() / "probe.toml";
  std::ofstream(config) << replaced(plumb::testing::read_file(d.dir() / "plumbd.toml"),
                                    "poll_interval_ms = 200\n",
                                    "poll_interval_ms = 200\nx = \"-dev_y\"\ny = \"+dev_x\"\n");
  auto p = plumbctl(d, "probe --sensor jy --config '" + config + "' --count 2 --json", false);
  ASSERT_EQ(p.rc, 0) << p.out << p.err;
  std::istringstream lines(p.out);
  int n = 0;
  for (std::string line; std::getline(lines, line);) {
    const json j = json::parse(line);
    ++n;
    EXPECT_NEAR(j["X_deg"].get<double>(), -j["y_deg"].get<double>(), 1e-9) << line;
    EXPECT_NEAR(j["Y_deg"].get<double>(), j["x_deg"].get<double>(), 1e-9) << line;
    EXPECT_NEAR(j["X_deg"].get<double>(), 0.03, 0.01) << line;  // the scenario's y is -0.03
    EXPECT_EQ(j["calibration_id"], cal_id);
    // The stored additive calibration moves the corrected tilt by its 0.2 deg.
    EXPECT_GT(std::hypot(j["xt_deg"].get<double>() - j["X_deg"].get<double>(),
                         j["yt_deg"].get<double>() - j["Y_deg"].get<double>()),
              0.1)
        << line;
  }
  EXPECT_EQ(n, 2);
  auto text = plumbctl(d, "probe --sensor jy --config '" + config + "'", false);
  EXPECT_EQ(text.rc, 0) << text.err;
  EXPECT_NE(text.out.find("sensor jy (jingyan-tll90s) on bus bus0"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("x = -dev_y, y = +dev_x"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("xt_deg"), std::string::npos) << text.out;
  auto unknown = plumbctl(d, "probe --sensor nope --config '" + config + "'", false);
  EXPECT_EQ(unknown.rc, 2);
  EXPECT_NE(unknown.err.find("no sensor 'nope' (configured: jy)"), std::string::npos)
      << unknown.err;
}

}  // namespace
