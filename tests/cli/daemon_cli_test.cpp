// SPDX-License-Identifier: Apache-2.0
// System tests of plumbd's socket and plumbctl's daemon commands: plumbsim behind a live
// plumbd, every command, permissions by peer credentials, malformed/oversize/interleaved
// requests, 50 concurrent clients, calib apply/rollback (docs/protocol.md).
#include <fcntl.h>
#include <grp.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <pwd.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "daemon_client.hpp"
#include "plumb/storage/reader.hpp"
#include "plumb/time.hpp"
#include "raw_conn.hpp"
#include "temp_dir.hpp"
#include "wait.hpp"

namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using namespace std::chrono_literals;
using plumb::testing::Conn;
using plumb::testing::eventually;

struct RunResult {
  int exit_code = -1;
  std::string out;
  std::string err;
};

struct AsUser {
  uid_t uid;
  gid_t gid;
  std::vector<gid_t> groups;
};

std::string read_all(int fd) {
  std::string s;
  char buf[4096];
  ssize_t r;
  while ((r = read(fd, buf, sizeof buf)) > 0) s.append(buf, static_cast<std::size_t>(r));
  return s;
}

// Runs a program, capturing stdout and stderr; optionally as another user.
RunResult run(const std::vector<std::string>& args, const std::optional<AsUser>& as = std::nullopt,
              const std::vector<std::string>& env = {}) {
  int out[2], err[2];
  if (pipe(out) != 0 || pipe(err) != 0) return {};
  const pid_t pid = fork();
  if (pid == 0) {
    dup2(out[1], 1);
    dup2(err[1], 2);
    close(out[0]);
    close(err[0]);
    if (as) {
      if (setgroups(as->groups.size(), as->groups.data()) != 0 || setgid(as->gid) != 0 ||
          setuid(as->uid) != 0) {
        _exit(99);
      }
    }
    for (const auto& e : env) putenv(const_cast<char*>(e.c_str()));
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(argv[0], argv.data());
    _exit(127);
  }
  close(out[1]);
  close(err[1]);
  RunResult r;
  // stderr is small; read stdout first then stderr (both bounded in these tests).
  std::thread t([&] { r.err = read_all(err[0]); });
  r.out = read_all(out[0]);
  t.join();
  close(out[0]);
  close(err[0]);
  int status = 0;
  waitpid(pid, &status, 0);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return r;
}

std::string unique_suffix() { return std::to_string(getpid() % 100000); }

class DaemonCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    tmp_ = std::make_unique<plumb::testing::TempDir>("plumb-dcli");
    dir_ = tmp_->path();
    chmod(dir_.c_str(), 0755);  // test users must reach the socket
    fs::create_directories(dir_ + "/bus");
    fs::create_directories(dir_ + "/state");
    fs::create_directories(dir_ + "/run");
    chmod((dir_ + "/run").c_str(), 0755);
    socket_ = dir_ + "/run/plumbd.sock";
    setup_users();

    // The embedded default configuration with this test's groups.
    auto def = run({PLUMBD_PATH, "--print-default-config"});
    std::string cfg = def.out;
    auto replace = [&](const std::string& from, const std::string& to) {
      const auto p = cfg.find(from);
      if (p != std::string::npos) cfg.replace(p, from.size(), to);
    };
    replace("read_group = \"plumb\"", "read_group = \"" + read_group_ + "\"");
    replace("admin_group = \"plumb-admin\"", "admin_group = \"" + admin_group_ + "\"");
    // These tests read back what the daemon stored (history, events); a short durability
    // window keeps them quick and independent of when an event happens to force a commit.
    replace("durability_window_s = 30", "durability_window_s = 2");
    config_ = dir_ + "/plumbd.toml";
    std::ofstream(config_) << cfg;

    // plumbsim: wait for its one line per bus.
    int out[2];
    ASSERT_EQ(pipe(out), 0);
    sim_pid_ = fork();
    if (sim_pid_ == 0) {
      dup2(out[1], 1);
      close(out[0]);
      const int devnull = open("/dev/null", O_WRONLY);
      dup2(devnull, 2);
      const std::string link = dir_ + "/bus";
      execl(PLUMBSIM_PATH, PLUMBSIM_PATH, "--scenario", PLUMB_SCENARIO, "--link-dir", link.c_str(),
            static_cast<char*>(nullptr));
      _exit(127);
    }
    close(out[1]);
    {
      char b[512];
      int lines = 0;
      while (lines < 2) {
        pollfd p{out[0], POLLIN, 0};
        ASSERT_GT(poll(&p, 1, 10000), 0) << "plumbsim did not get ready";
        const ssize_t r = read(out[0], b, sizeof b);
        ASSERT_GT(r, 0);
        for (ssize_t i = 0; i < r; ++i) lines += b[i] == '\n';
      }
    }
    sim_out_ = out[0];

    daemon_pid_ = fork();
    if (daemon_pid_ == 0) {
      setenv("PLUMB_BUS_DIR", (dir_ + "/bus").c_str(), 1);
      setenv("STATE_DIRECTORY", (dir_ + "/state").c_str(), 1);
      setenv("RUNTIME_DIRECTORY", (dir_ + "/run").c_str(), 1);
      const int log = open((dir_ + "/plumbd.log").c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      dup2(log, 1);
      dup2(log, 2);
      execl(PLUMBD_PATH, PLUMBD_PATH, "-c", config_.c_str(), static_cast<char*>(nullptr));
      _exit(127);
    }
    // Ready when the socket answers and every sensor has a reading.
    const auto deadline = std::chrono::steady_clock::now() + 20s;
    bool ready = false;
    while (!ready && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(200ms);
      Conn c(socket_);
      if (!c.ok()) continue;
      auto r = c.call("sensors");
      if (!r || !(*r)["ok"].get<bool>()) continue;
      ready = true;
      for (const auto& s : (*r)["result"]["sensors"]) {
        if (s["readings"].get<int>() < 1) ready = false;
      }
    }
    ASSERT_TRUE(ready) << "plumbd did not get ready; log in " << dir_ << "/plumbd.log";
  }

  static void TearDownTestSuite() {
    if (daemon_pid_ > 0) {
      kill(daemon_pid_, SIGTERM);
      waitpid(daemon_pid_, nullptr, 0);
    }
    if (sim_pid_ > 0) {
      kill(sim_pid_, SIGTERM);
      waitpid(sim_pid_, nullptr, 0);
    }
    if (sim_out_ >= 0) close(sim_out_);
    teardown_users();
    tmp_.reset();
  }

  static void setup_users() {
    const std::string sfx = unique_suffix();
    read_group_ = "plumbtr" + sfx;
    admin_group_ = "plumbta" + sfx;
    if (geteuid() != 0) {
      users_reason_ = "not running as root: cannot create test users";
      return;
    }
    auto sh = [](const std::string& cmd) {
      return std::system((cmd + " >/dev/null 2>&1").c_str());
    };
    if (sh("groupadd " + read_group_) != 0 || sh("groupadd " + admin_group_) != 0) {
      users_reason_ = "groupadd failed";
      return;
    }
    groups_created_ = true;
    reader_user_ = "plumbtu" + sfx;
    nobody_user_ = "plumbtn" + sfx;
    if (sh("useradd -M -N -g users -G " + read_group_ + " " + reader_user_) != 0 ||
        sh("useradd -M -N -g users " + nobody_user_) != 0) {
      users_reason_ = "useradd failed";
      return;
    }
    users_created_ = true;
  }

  static void teardown_users() {
    auto sh = [](const std::string& cmd) {
      return std::system((cmd + " >/dev/null 2>&1").c_str());
    };
    if (users_created_) {
      sh("userdel " + reader_user_);
      sh("userdel " + nobody_user_);
    }
    if (groups_created_) {
      sh("groupdel " + read_group_);
      sh("groupdel " + admin_group_);
    }
  }

  // The user's ids with its supplementary groups, as login would set them.
  static std::optional<AsUser> as_user(const std::string& name) {
    passwd* pw = getpwnam(name.c_str());
    if (pw == nullptr) return std::nullopt;
    AsUser u{pw->pw_uid, pw->pw_gid, {}};
    int n = 64;
    std::vector<gid_t> gs(static_cast<std::size_t>(n));
    if (getgrouplist(name.c_str(), pw->pw_gid, gs.data(), &n) < 0) return std::nullopt;
    gs.resize(static_cast<std::size_t>(n));
    u.groups = gs;
    return u;
  }

  static RunResult ctl(std::vector<std::string> args,
                       const std::optional<AsUser>& as = std::nullopt) {
    args.insert(args.begin(), PLUMBCTL_PATH);
    args.push_back("--socket");
    args.push_back(socket_);
    return run(args, as);
  }

  static json ctl_json(std::vector<std::string> args) {
    args.push_back("--json");
    auto r = ctl(args);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    json j = json::parse(r.out, nullptr, false);
    EXPECT_FALSE(j.is_discarded()) << r.out;
    return j;
  }

  static std::map<std::string, std::int64_t> polls() {
    std::map<std::string, std::int64_t> m;
    Conn c(socket_);
    auto r = c.call("sensors");
    if (!r) return m;
    // Good readings of sensors that are ok (tower3's level2 stops answering for a while by
    // design: it is left out then, and -1 marks it).
    for (const auto& s : (*r)["result"]["sensors"]) {
      m[s["id"]] = s["state"] == "ok" ? s["readings"].get<std::int64_t>() : -1;
    }
    return m;
  }

  static inline std::unique_ptr<plumb::testing::TempDir> tmp_;
  static inline std::string dir_, socket_, config_;
  static inline pid_t sim_pid_ = -1, daemon_pid_ = -1;
  static inline int sim_out_ = -1;
  static inline std::string read_group_, admin_group_, reader_user_, nobody_user_, users_reason_;
  static inline bool groups_created_ = false, users_created_ = false;
};

TEST_F(DaemonCli, StatusSensorsLatestTower) {
  // status exits 0, 1 or 2 by the sensors' states (tower3's level2 stops answering for a
  // while by design); --json exits the same.
  auto sr = ctl({"status", "--json"});
  EXPECT_LE(sr.exit_code, 2) << sr.err;
  auto st = json::parse(sr.out);
  EXPECT_EQ(st["daemon"]["protocol"], 1);
  EXPECT_EQ(st["health"]["sensors"], 4);
  EXPECT_EQ(sr.exit_code, st["health"]["faulted"].get<int>() > 0    ? 2
                          : st["health"]["degraded"].get<int>() > 0 ? 1
                                                                    : 0)
      << sr.out;
  auto people = ctl({"status"});
  EXPECT_LE(people.exit_code, 2);
  EXPECT_NE(people.out.find("plumbd pid"), std::string::npos);

  auto se = ctl_json({"sensors"});
  ASSERT_EQ(se["sensors"].size(), 4u);
  EXPECT_EQ(ctl({"sensors"}).exit_code, 0);

  auto la = ctl_json({"latest"});
  ASSERT_EQ(la["samples"].size(), 4u);
  EXPECT_TRUE(la["samples"][0]["xt_deg"].is_number());
  EXPECT_EQ(la["samples"][0]["utc"].get<std::string>().back(), 'Z');
  EXPECT_EQ(ctl_json({"latest", "L1-wit"})["samples"].size(), 1u);
  auto unknown = ctl({"latest", "no-such"});
  EXPECT_EQ(unknown.exit_code, 2) << unknown.err;

  // Tower values need a fresh reading of every level: retry for a few seconds.
  RunResult tw;
  for (int i = 0; i < 20; ++i) {
    tw = ctl({"tower", "--json"});
    if (tw.exit_code == 0) break;
    std::this_thread::sleep_for(250ms);
  }
  ASSERT_EQ(tw.exit_code, 0) << tw.err;
  auto t = json::parse(tw.out);
  EXPECT_EQ(t["levels"].size(), 3u);
  EXPECT_TRUE(t["top"]["dn_m"].is_number());
  EXPECT_EQ(t["base"], "fixed");  // the example's [tower] base, conventions.md §5
  const auto text = ctl({"tower"});
  EXPECT_EQ(text.exit_code, 0);
  EXPECT_NE(text.out.find("base fixed"), std::string::npos) << text.out;
}

TEST_F(DaemonCli, WatchHistoryEventsReload) {
  auto w = ctl({"watch", "--count", "3", "--json"});
  ASSERT_EQ(w.exit_code, 0) << w.err;
  std::istringstream lines(w.out);
  std::string line;
  int n = 0;
  while (std::getline(lines, line)) {
    auto j = json::parse(line);
    EXPECT_TRUE(j.contains("sensor"));
    // Each sensor's latest from before the watch began comes first, marked and not counted.
    if (!j.value("stale", false)) ++n;
  }
  EXPECT_EQ(n, 3);
  EXPECT_EQ(ctl({"watch", "--count", "1", "--sensor", "L2-jy"}).exit_code, 0);

  // History: wait until a sample is committed (batches, and a durability window, delay it).
  json h, raw;
  EXPECT_TRUE(eventually([&] {
    h = ctl_json({"history", "L1-wit", "--from", "-1h", "--points", "100"});
    raw = ctl_json({"history", "L1-wit", "--from", "-1h", "--raw"});
    return h["points"].size() >= 1u && raw["points"].size() >= 1u;
  })) << h.dump()
      << "\n"
      << raw.dump();
  EXPECT_GE(h["points"].size(), 1u);
  EXPECT_EQ(h["values"], "corrected");
  ASSERT_GE(raw["points"].size(), 1u);
  EXPECT_TRUE(raw["points"][0].contains("x_deg"));
  auto csv = ctl({"history", "L1-wit", "--from", "-1h", "--csv"});
  EXPECT_EQ(csv.exit_code, 0);
  EXPECT_EQ(csv.out.rfind("utc,utc_ns,sensor,calibration_id,count,xt_deg", 0), 0u) << csv.out;
  EXPECT_EQ(ctl({"history", "L1-wit", "--from", "yesterday-ish"}).exit_code, 2);

  auto ev = ctl_json({"events"});
  bool start = false;
  for (const auto& e : ev["events"]) start |= e["kind"] == "daemon_start";
  EXPECT_TRUE(start);
  EXPECT_EQ(ctl({"events", "--kind", "daemon_start"}).exit_code, 0);

  auto rl = ctl({"reload"});
  EXPECT_EQ(rl.exit_code, 0) << rl.err;
  bool reloaded = false;
  for (int i = 0; i < 40 && !reloaded; ++i) {
    std::this_thread::sleep_for(250ms);
    auto e = ctl_json({"events", "--kind", "reload"});
    reloaded = !e["events"].empty();
  }
  EXPECT_TRUE(reloaded);
  EXPECT_LE(ctl({"status"}).exit_code, 2);  // still answering after the reload
}

TEST_F(DaemonCli, NotRunningMessage) {
  auto r = run({PLUMBCTL_PATH, "status", "--socket", dir_ + "/nothing.sock"});
  EXPECT_EQ(r.exit_code, 5);
  EXPECT_NE(r.err.find("not running"), std::string::npos) << r.err;
}

TEST_F(DaemonCli, CalibApplyRollbackHistory) {
  const std::string doc = dir_ + "/solve.json";
  auto solve = run({PLUMBCTL_PATH, "calib", "solve", PLUMB_TABLE1_CSV, "--json"});
  ASSERT_EQ(solve.exit_code, 0) << solve.err;
  std::ofstream(doc) << solve.out;
  const auto solved = json::parse(solve.out);
  const std::string model = solved["recommended"];

  // First an exported calibration with zero corrections (rollback needs an earlier one).
  const std::string zero = dir_ + "/zero.json";
  std::ofstream(zero)
      << R"({"model":"additive","parameters":[{"name":"pitch_correction_deg","value":0},{"name":"roll_correction_deg","value":0}]})";
  auto z = ctl({"calib", "apply", "L1-wit", "--file", zero, "--json"});
  ASSERT_EQ(z.exit_code, 0) << z.err;
  const std::int64_t id_before = json::parse(z.out)["calibration_id"];
  json before;
  for (int i = 0; i < 40; ++i) {
    before = ctl_json({"latest", "L1-wit"})["samples"][0];
    if (before["calibration_id"] == id_before) break;
    std::this_thread::sleep_for(200ms);
  }
  ASSERT_EQ(before["calibration_id"], id_before);
  auto ap = ctl({"calib", "apply", "L1-wit", "--file", doc, "--json"});
  ASSERT_EQ(ap.exit_code, 0) << ap.err;
  const auto applied = json::parse(ap.out);
  const std::int64_t id = applied["calibration_id"];
  const std::int64_t t_apply = applied["effective_utc_ns"];
  EXPECT_GT(id, id_before);

  // New samples carry the new calibration and different corrected values.
  json after;
  for (int i = 0; i < 40; ++i) {
    after = ctl_json({"latest", "L1-wit"})["samples"][0];
    if (after["calibration_id"] == id) break;
    std::this_thread::sleep_for(200ms);
  }
  ASSERT_EQ(after["calibration_id"], id);
  EXPECT_GT(after["utc_ns"].get<std::int64_t>(), t_apply);
  // Table 1's offsets are about 0.1 and 0.2 deg: the corrected values move by about that
  // much, far more than the simulated sway and noise (0.01 deg) in a second or two.
  const double dxt = after["xt_deg"].get<double>() - before["xt_deg"].get<double>();
  const double dyt = after["yt_deg"].get<double>() - before["yt_deg"].get<double>();
  EXPECT_GT(std::hypot(dxt, dyt), 0.05) << dxt << " " << dyt;

  auto show = ctl_json({"calib", "show", "L1-wit"});
  EXPECT_EQ(show["sensors"][0]["calibration_id"], id);
  EXPECT_EQ(show["sensors"][0]["calibration"]["model"], model);
  EXPECT_EQ(ctl({"calib", "show"}).exit_code, 0);

  auto rb = ctl({"calib", "rollback", "L1-wit", "--json"});
  ASSERT_EQ(rb.exit_code, 0) << rb.err;
  EXPECT_EQ(json::parse(rb.out)["calibration_id"], id_before);
  json back;
  for (int i = 0; i < 40; ++i) {
    back = ctl_json({"latest", "L1-wit"})["samples"][0];
    if (back["calibration_id"] == id_before) break;
    std::this_thread::sleep_for(200ms);
  }
  EXPECT_EQ(back["calibration_id"], id_before);

  auto hist = ctl_json({"calib", "history", "L1-wit"});
  ASSERT_EQ(hist["sensors"].size(), 1u);
  EXPECT_EQ(hist["sensors"][0]["calibrations"].size(), 2u);
  EXPECT_EQ(hist["sensors"][0]["activations"].size(), 3u);  // two applies and the rollback
  EXPECT_EQ(ctl({"calib", "history", "L1-wit"}).exit_code, 0);

  // Stored samples keep the calibration id they were corrected with: wait until one corrected
  // with the new calibration is committed.
  int with_new = 0, old_before_apply_wrong = 0;
  EXPECT_TRUE(eventually([&] {
    auto reader = plumb::storage::Reader::open(dir_ + "/state/plumb.db");
    if (!reader) return false;
    auto samples = reader->samples("L1-wit", 0, plumb::utc_ns());
    if (!samples) return false;
    with_new = old_before_apply_wrong = 0;
    for (const auto& s : *samples) {
      if (!s.sample.corrected) continue;
      if (s.sample.corrected->calibration_id == id) ++with_new;
      if (s.sample.time.utc_ns < t_apply && s.sample.corrected->calibration_id == id) {
        ++old_before_apply_wrong;
      }
    }
    return with_new >= 1;
  }));
  EXPECT_GE(with_new, 1);
  EXPECT_EQ(old_before_apply_wrong, 0);

  // A document that is not a calibration is refused (exit 3), the sensor unchanged.
  const std::string bad = dir_ + "/bad.json";
  std::ofstream(bad) << R"({"hello": 1})";
  EXPECT_EQ(ctl({"calib", "apply", "L1-wit", "--file", bad}).exit_code, 3);
  EXPECT_EQ(ctl({"calib", "apply", "L1-wit", "--file", dir_ + "/missing.json"}).exit_code, 3);
}

TEST_F(DaemonCli, MalformedOversizeInterleaved) {
  Conn c(socket_);
  ASSERT_TRUE(c.ok());
  ASSERT_TRUE(c.send_raw("{not json\n"));
  auto r = c.reply();
  ASSERT_TRUE(r);
  EXPECT_EQ((*r)["v"], 1);
  EXPECT_EQ((*r)["error"]["code"], 1);
  ASSERT_TRUE(
      c.send_raw("[1,2]\n{\"method\":\"nope\",\"id\":\"x\"}\n{\"method\":\"history\",\"id\":3}\n"));
  EXPECT_EQ((*c.reply())["error"]["code"], 2);
  auto unknown = c.reply();
  EXPECT_EQ((*unknown)["error"]["code"], 3);
  EXPECT_EQ((*unknown)["id"], "x");
  EXPECT_EQ((*c.reply())["error"]["code"], 4);  // history without sensor
  ASSERT_TRUE(c.send_raw("{\"v\":2,\"method\":\"status\"}\n"));
  EXPECT_EQ((*c.reply())["error"]["code"], 12);

  // Oversize: refused, and the connection goes on.
  ASSERT_TRUE(c.send_raw(std::string(100'000, 'x') + "\n"));
  auto big = c.reply();
  ASSERT_TRUE(big);
  EXPECT_EQ((*big)["error"]["code"], 5);
  auto after = c.call("status", json::object(), 9);
  ASSERT_TRUE(after);
  EXPECT_TRUE((*after)["ok"].get<bool>());
  EXPECT_EQ((*after)["id"], 9);

  // Interleaved: one request split over writes while another connection asks in between.
  Conn d(socket_);
  ASSERT_TRUE(c.send_raw("{\"id\":41,\"meth"));
  auto dr = d.call("latest", json::object(), 42);
  ASSERT_TRUE(dr);
  EXPECT_EQ((*dr)["id"], 42);
  ASSERT_TRUE(c.send_raw("od\":\"sensors\"}\n{\"id\":43,\"method\":\"status\"}\n"));
  auto r41 = c.reply();
  auto r43 = c.reply();
  ASSERT_TRUE(r41 && r43);
  EXPECT_EQ((*r41)["id"], 41);
  EXPECT_TRUE((*r41)["ok"].get<bool>());
  EXPECT_EQ((*r43)["id"], 43);

  // A client that leaves mid-stream costs nothing.
  {
    Conn w(socket_);
    ASSERT_TRUE(w.send_raw("{\"method\":\"watch\"}\n"));
    ASSERT_TRUE(w.reply());
  }
  std::this_thread::sleep_for(300ms);
  EXPECT_TRUE(c.call("status"));
}

// A client that half-closes after sending (`nc -U`, socat, a shell here-document) gets every
// reply, storage requests answered by a worker included, and its last request counts without
// a newline; then the daemon closes the connection.
TEST_F(DaemonCli, HalfClosedClientGetsEveryReply) {
  Conn c(socket_);
  ASSERT_TRUE(c.ok());
  ASSERT_TRUE(
      c.send_raw("{\"id\":1,\"method\":\"status\"}\n{\"id\":2,\"method\":\"events\"}\n"
                 "{\"id\":3,\"method\":\"sensors\"}"));
  ASSERT_EQ(::shutdown(c.fd(), SHUT_WR), 0);
  for (int id = 1; id <= 3; ++id) {
    auto r = c.reply();
    ASSERT_TRUE(r) << "no reply " << id;
    EXPECT_EQ((*r)["id"], id);
    EXPECT_TRUE((*r)["ok"].get<bool>()) << r->dump();
  }
  pollfd p{c.fd(), POLLIN, 0};
  ASSERT_EQ(::poll(&p, 1, 5000), 1) << "the daemon did not close the connection";
  char b[16];
  EXPECT_EQ(::recv(c.fd(), b, sizeof b, 0), 0);  // EOF: nothing more was sent
  EXPECT_TRUE(Conn(socket_).call("status"));     // and the daemon goes on
}

TEST_F(DaemonCli, FiftyClientsPollRateKept) {
  const auto before = polls();
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<std::unique_ptr<Conn>> stalled;
  for (int i = 0; i < 15; ++i) {  // watchers and history askers that never read
    auto c = std::make_unique<Conn>(socket_);
    ASSERT_TRUE(c->ok());
    std::string req = i % 2 == 0 ? "{\"method\":\"watch\"}\n"
                                 : "{\"method\":\"history\",\"params\":{\"sensor\":\"L1-wit\"}}\n";
    for (int k = 0; k < 20; ++k) c->send_raw(req);
    stalled.push_back(std::move(c));
  }
  for (int i = 0; i < 5; ++i) {  // half a request, then silence
    auto c = std::make_unique<Conn>(socket_);
    c->send_raw("{\"method\":\"sta");
    stalled.push_back(std::move(c));
  }
  std::atomic<int> good{0}, bad{0};
  std::vector<std::thread> threads;
  for (int i = 0; i < 30; ++i) {
    threads.emplace_back([&, i] {
      Conn c(socket_);
      if (!c.ok()) {
        ++bad;
        return;
      }
      const auto end = std::chrono::steady_clock::now() + 3s;
      while (std::chrono::steady_clock::now() < end) {
        if (i % 3 == 0) {  // garbage, then a real request on the same connection
          c.send_raw("\x01\x02garbage}}\n");
          auto g = c.reply();
          if (!g || (*g)["error"]["code"] != 1) ++bad;
        }
        auto r = c.call(i % 2 == 0 ? "latest" : "status");
        if (r && (*r)["ok"].get<bool>())
          ++good;
        else
          ++bad;
        std::this_thread::sleep_for(20ms);
      }
    });
  }
  for (auto& t : threads) t.join();
  const double elapsed_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const auto after = polls();
  EXPECT_EQ(bad.load(), 0);
  EXPECT_GT(good.load(), 100);
  // Every sensor (1 Hz) kept its rate: at least elapsed - 1.5 polls.
  int checked = 0;
  for (const auto& [id, n] : before) {
    if (n < 0 || after.at(id) < 0) continue;
    ++checked;
    EXPECT_GE(static_cast<double>(after.at(id) - n), elapsed_s - 1.5) << id;
  }
  EXPECT_GE(checked, 3);
  stalled.clear();
  Conn c(socket_);
  EXPECT_TRUE(c.call("status"));
}

TEST_F(DaemonCli, PermissionsFromPeerCredentials) {
  if (!users_created_) GTEST_SKIP() << users_reason_;
  const auto reader = as_user(reader_user_);
  const auto nobody = as_user(nobody_user_);
  ASSERT_TRUE(reader && nobody);
  // The read group only as a supplementary group of the reader.
  EXPECT_NE(reader->gid, getgrnam(read_group_.c_str())->gr_gid);

  for (const auto& cmd : std::vector<std::vector<std::string>>{
           {"status"}, {"sensors"}, {"latest"}, {"events"}, {"calib", "show"}}) {
    auto r = ctl(cmd, reader);
    // status: 0 ok, 1 degraded, 2 faulted (a sensor of tower3 stops answering for a while).
    EXPECT_LE(r.exit_code, cmd[0] == "status" ? 2 : 0) << cmd[0] << ": " << r.err;
  }
  const std::string doc = dir_ + "/perm.json";
  std::ofstream(doc)
      << R"({"model":"additive","parameters":{"pitch_correction_deg":0.1,"roll_correction_deg":-0.2}})";
  chmod(doc.c_str(), 0644);
  for (const auto& cmd :
       std::vector<std::vector<std::string>>{{"calib", "apply", "L1-wit", "--file", doc},
                                             {"calib", "rollback", "L1-wit"},
                                             {"reload"}}) {
    auto r = ctl(cmd, reader);
    EXPECT_EQ(r.exit_code, 6) << cmd[0] << ": " << r.err;
    EXPECT_NE(r.err.find(admin_group_), std::string::npos) << r.err;
  }
  for (const auto& cmd : std::vector<std::vector<std::string>>{
           {"status"}, {"latest"}, {"calib", "apply", "L1-wit", "--file", doc}, {"reload"}}) {
    auto r = ctl(cmd, nobody);
    EXPECT_EQ(r.exit_code, 6) << cmd[0] << ": " << r.err;
    EXPECT_NE(r.err.find(read_group_), std::string::npos) << r.err;
  }
  // Refusals are events of their own kind (stored with the writer's next batch: poll).
  int denied = 0;
  json ev;
  const auto deadline = std::chrono::steady_clock::now() + 15s;
  while (denied < 3 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(200ms);
    ev = ctl_json({"events", "--kind", "access_denied"});
    denied = 0;
    for (const auto& e : ev["events"]) {
      EXPECT_EQ(e["kind"], "access_denied") << e.dump();
      denied += e["detail"].get<std::string>().find("access denied") != std::string::npos;
    }
  }
  EXPECT_GE(denied, 3) << ev.dump();
  auto notes = ctl_json({"events", "--kind", "storage_note"});
  for (const auto& e : notes["events"]) {
    EXPECT_EQ(e["detail"].get<std::string>().find("access denied"), std::string::npos) << e.dump();
  }
}

}  // namespace
