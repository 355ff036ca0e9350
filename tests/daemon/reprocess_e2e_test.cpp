// SPDX-License-Identifier: Apache-2.0
// The reprocess path of issue 11 end to end: a database pre-filled (BulkLoader, the writer's
// encoding and rollups) with a long 1 Hz history of one sensor, the real plumbd polling two
// simulated sensors of plumbsim, and the real plumbctl applying a calibration document with
// `--reprocess-from all`. Checked: the history before and after (every re-corrected value is
// the raw value corrected by the calibration, docs/conventions.md §6, raw values untouched),
// the minute and hour rollups rebuilt (equal to the aggregates of the re-corrected samples),
// the worst gap between consecutive stored samples of every polled sensor while the job ran
// (at most poll_interval_ms + response_timeout_ms of the config, docs/protocol.md
// calib.reprocess.status), and plumbctl's progress: JSON lines when stdout is not a terminal,
// the bar on a pseudo-terminal, and `calib reprocess-status`.
//
// The history is 1,000,000 samples (the issue's figure). Under AddressSanitizer (CI's second
// run) everything runs several times slower, so the history is 200,000 samples there: the
// job still spans 100 chunks, and the gap bound is the same.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <pty.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "bulk_history.hpp"
#include "plumb/storage/reader.hpp"
#include "plumb/time.hpp"
#include "process_util.hpp"
#include "rig.hpp"
#include "socket_client.hpp"
#include "tower_toml.hpp"

namespace {

using namespace plumb::testing;  // the support library (tests/support)
using namespace std::chrono_literals;

#if defined(__SANITIZE_ADDRESS__)
constexpr std::int64_t kHistory = 200'000;
#else
constexpr std::int64_t kHistory = 1'000'000;
#endif
constexpr int kPollIntervalMs = 250;
constexpr int kResponseTimeoutMs = 250;
constexpr std::int64_t kSecondNs = 1'000'000'000;
constexpr std::int64_t kHourNs = 3600 * kSecondNs;
constexpr double kOffsetXDeg = 0.2;  // the calibration applied: mounting, no yaw
constexpr double kOffsetYDeg = -0.1;
constexpr double kPi = 3.14159265358979323846;

const std::string kScenario = one_bus_scenario_json(5, R"(
      {"id": "jy1", "preset": "jingyan-tll90s", "address": 1,
       "tilt": {"x_deg": 0.05, "y_deg": -0.03}, "noise_deg": 0.001},
      {"id": "jy2", "preset": "jingyan-tll90s", "address": 2,
       "tilt": {"x_deg": -0.02, "y_deg": 0.04}, "noise_deg": 0.001})");

std::string config_text(const TempDir& dir) {
  return tower_toml("reproc") + modbus_bus_toml(dir / "bus/bus0", "", kResponseTimeoutMs) +
         sensor_toml("jy1", 1, kPollIntervalMs) + sensor_toml("jy2", 2, kPollIntervalMs) +
         storage_socket_toml(dir / "state/plumb.db", dir / "plumbd.sock", "batch_max_ms = 200\n");
}

// The raw history of jy1 (tests/support/bulk_history.hpp).
double raw_x(std::int64_t i) { return history_x_deg(i); }
double raw_y(std::int64_t i) { return history_y_deg(i); }

// The mounting model with psi = 0 for an asin sensor with the default axes and no bracket
// (docs/conventions.md §6): sin(X_P) = sin(X) + sin(offset_x), likewise Y.
double corrected(double raw_deg, double offset_deg) {
  const double r = kPi / 180.0;
  return std::asin(std::sin(raw_deg * r) + std::sin(offset_deg * r)) / r;
}

// plumbctl with its stdout (and stderr) on a pseudo-terminal: (exit status, what it wrote).
std::pair<int, std::string> plumbctl_on_pty(const TempDir& dir,
                                            const std::vector<std::string>& args) {
  int master = -1;
  const pid_t pid = ::forkpty(&master, nullptr, nullptr, nullptr);
  if (pid < 0) return {-1, ""};
  if (pid == 0) {
    ::setenv("PLUMB_SOCKET", (dir / "plumbd.sock").c_str(), 1);
    std::vector<char*> argv;
    std::string path = PLUMBCTL_PATH;
    argv.push_back(path.data());
    std::vector<std::string> copy = args;
    for (auto& a : copy) argv.push_back(a.data());
    argv.push_back(nullptr);
    ::execv(path.c_str(), argv.data());
    ::_exit(127);
  }
  std::string got;
  char buf[4096];
  for (;;) {  // until the child closes the terminal (EIO on Linux) or EOF
    const ssize_t n = ::read(master, buf, sizeof buf);
    if (n <= 0) break;
    got.append(buf, static_cast<std::size_t>(n));
  }
  ::close(master);
  int st = 0;
  ::waitpid(pid, &st, 0);
  return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, got};
}

struct Agg {
  std::int64_t n = 0;
  double sum = 0, min = std::numeric_limits<double>::infinity(),
         max = -std::numeric_limits<double>::infinity();
  void add(double v) {
    ++n;
    sum += v;
    min = std::min(min, v);
    max = std::max(max, v);
  }
};

TEST(ReprocessEndToEnd, HistoryRecorrectedRollupsRebuiltPollingNeverStalls) {
  TempDir dir;
  std::system(("mkdir -p '" + dir / "state" + "' '" + dir / "bus" + "'").c_str());
  const std::string db = dir / "state/plumb.db";

  // The history ends on an hour boundary two hours before now: its hours hold no fresh sample.
  const std::int64_t end_ns = (plumb::utc_ns() / kHourNs - 2) * kHourNs;
  const std::int64_t start_ns = end_ns - kHistory * kSecondNs;
  const auto load_begin = std::chrono::steady_clock::now();
  ASSERT_EQ(load_history(db, "jy1", start_ns, kHistory), "");
  const double load_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - load_begin).count();

  // Before: the stored hours of the history, with the nominal correction.
  std::map<std::int64_t, double> hour_xt_before;
  {
    auto rd = plumb::storage::Reader::open(db);
    ASSERT_TRUE(rd) << rd.error().message;
    auto hours = rd->rollups("jy1", 3600, start_ns - kHourNs, end_ns);
    ASSERT_TRUE(hours) << hours.error().message;
    ASSERT_GE(hours->size(), static_cast<std::size_t>(kHistory / 3600));
    for (const auto& h : *hours) hour_xt_before[h.start_utc_ns] = h.xt.mean_deg;
  }

  std::ofstream(dir / "scenario.json") << kScenario;
  std::ofstream(dir / "plumbd.toml") << config_text(dir);
  SimProcess sim(dir, dir / "scenario.json");
  ASSERT_TRUE(sim.ready()) << sim.err();
  DaemonProcess daemon(dir, dir / "plumbd.toml");
  // Both sensors polled and stored.
  auto stored_after = [&](const std::string& sensor, std::int64_t t_ns) {
    auto rd = plumb::storage::Reader::open(db);
    if (!rd) return false;
    auto s = rd->latest(sensor);
    return s && *s && (*s)->sample.time.utc_ns > t_ns;
  };
  const std::int64_t daemon_start = plumb::utc_ns();
  {
    const auto until = std::chrono::steady_clock::now() + 60s;
    while (std::chrono::steady_clock::now() < until &&
           !(stored_after("jy1", daemon_start) && stored_after("jy2", daemon_start)))
      std::this_thread::sleep_for(100ms);
    ASSERT_TRUE(stored_after("jy1", daemon_start) && stored_after("jy2", daemon_start))
        << read_file(dir / "d.err");
  }

  // Apply with a reprocess of every stored sample; stdout is a file, so plumbctl follows the
  // job with one JSON object per line until it is done.
  std::ofstream(dir / "cal.json") << nlohmann::json{
      {"model", "mounting"},
      {"parameters",
       {{"yaw_deg", 0.0},
        {"offset_x_deg", kOffsetXDeg},
        {"offset_y_deg", kOffsetYDeg}}}}.dump();
  const auto job_begin = std::chrono::steady_clock::now();
  auto [as, ao] = plumbctl(dir, "calib apply jy1 --file '" + dir / "cal.json" +
                                    "' --model mounting --reprocess-from all --json");
  const double job_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - job_begin).count();
  ASSERT_EQ(as, 0) << ao << read_file(dir / "ctl.err");
  std::vector<nlohmann::json> lines;
  {
    std::istringstream in(ao);
    std::string line;
    while (std::getline(in, line)) lines.push_back(nlohmann::json::parse(line));
  }
  ASSERT_GE(lines.size(), 3u) << ao;  // the apply reply, then >= 2 progress lines
  const auto& reply = lines.front();
  const std::int64_t cal_id = reply["calibration_id"].get<std::int64_t>();
  ASSERT_TRUE(reply["reprocess"].is_object()) << reply.dump();
  const std::int64_t job_id = reply["reprocess"]["job"].get<std::int64_t>();
  const std::int64_t total = reply["reprocess"]["total"].get<std::int64_t>();
  EXPECT_GE(total, kHistory);  // the history and the samples polled before the apply
  std::int64_t last_done = -1;
  for (std::size_t k = 1; k < lines.size(); ++k) {
    EXPECT_EQ(lines[k]["job"], job_id) << lines[k].dump();
    const std::int64_t done = lines[k]["done"].get<std::int64_t>();
    EXPECT_GE(done, last_done) << "progress went back";
    last_done = done;
    if (k + 1 < lines.size()) {
      EXPECT_EQ(lines[k]["state"], "running") << lines[k].dump();
    }
  }
  EXPECT_EQ(lines.back()["state"], "done") << lines.back().dump();
  // Samples polled just before the apply but still in the pipeline when the job counted its
  // total are committed later and re-corrected too: the final total may exceed the first by
  // the few polls in flight, and done equals it.
  const std::int64_t final_total = lines.back()["total"].get<std::int64_t>();
  EXPECT_GE(final_total, total);
  EXPECT_LE(final_total - total, 50) << "more than the polls in flight at the apply";
  EXPECT_EQ(lines.back()["done"], final_total);
  EXPECT_DOUBLE_EQ(lines.back()["fraction"].get<double>(), 1.0);

  // reprocess-status: the table, and --follow on a terminal draws the bar (complete).
  {
    auto [rs, ro] = plumbctl(dir, "calib reprocess-status jy1");
    ASSERT_EQ(rs, 0) << ro << read_file(dir / "ctl.err");
    EXPECT_NE(ro.find("JOB"), std::string::npos) << ro;
    EXPECT_NE(ro.find("done"), std::string::npos) << ro;
    EXPECT_NE(ro.find("100.0%"), std::string::npos) << ro;
    EXPECT_NE(ro.find(std::to_string(final_total)), std::string::npos) << ro;
    auto [ps, po] = plumbctl_on_pty(dir, {"calib", "reprocess-status", "jy1", "--follow"});
    ASSERT_EQ(ps, 0) << po;
    const std::string bar = "\rreprocess job " + std::to_string(job_id) + " [" +
                            std::string(40, '#') + "] 100.0% " + std::to_string(final_total) + "/" +
                            std::to_string(final_total) + " done";
    EXPECT_NE(po.find(bar), std::string::npos) << po;
    EXPECT_EQ(po.find('{'), std::string::npos) << "JSON on a terminal: " << po;
  }

  plumb::storage::ReprocessJob job;
  {
    auto rd = plumb::storage::Reader::open(db);
    ASSERT_TRUE(rd);
    auto jobs = rd->reprocess_jobs("jy1");
    ASSERT_TRUE(jobs) << jobs.error().message;
    ASSERT_EQ(jobs->size(), 1u);
    job = jobs->front();
  }
  ASSERT_EQ(job.state, "done");
  EXPECT_EQ(job.calibration_id, cal_id);

  // (a) history after: every sample of the history carries the new calibration and the raw
  // value corrected by it (1e-6 deg: the storage's grid); raw values unchanged.
  // (b) rollups: each minute and hour of the history equals the aggregates of its samples;
  // the hour means moved by about the offsets (sin-space addition, at these small tilts
  // within 1e-5 deg of the offset).
  {
    auto rd = plumb::storage::Reader::open(db);
    ASSERT_TRUE(rd);
    std::int64_t seen = 0, bad = 0, bad_rollups = 0;
    for (std::int64_t h = start_ns / kHourNs * kHourNs; h < end_ns; h += kHourNs) {
      auto rows = rd->samples("jy1", h, h + kHourNs);
      ASSERT_TRUE(rows) << rows.error().message;
      std::map<std::int64_t, std::pair<Agg, Agg>> minutes;  // minute start -> (xt, yt)
      Agg hx, hy;
      for (const auto& r : *rows) {
        const auto& s = r.sample;
        const std::int64_t i = (s.time.utc_ns - start_ns) / kSecondNs;
        ++seen;
        const bool ok = s.x_deg == raw_x(i) && s.y_deg == raw_y(i) && s.corrected &&
                        s.corrected->calibration_id == cal_id &&
                        std::fabs(s.corrected->xt_deg - corrected(raw_x(i), kOffsetXDeg)) <= 1e-6 &&
                        std::fabs(s.corrected->yt_deg - corrected(raw_y(i), kOffsetYDeg)) <= 1e-6;
        if (!ok && ++bad <= 5) {
          ADD_FAILURE() << "sample " << i << ": raw " << s.x_deg << "/" << s.y_deg << " corrected "
                        << (s.corrected ? s.corrected->xt_deg
                                        : std::numeric_limits<double>::quiet_NaN())
                        << "/"
                        << (s.corrected ? s.corrected->yt_deg
                                        : std::numeric_limits<double>::quiet_NaN())
                        << " cal " << (s.corrected ? s.corrected->calibration_id : -1);
        }
        if (!s.corrected) continue;
        auto& m = minutes[s.time.utc_ns / (60 * kSecondNs) * 60 * kSecondNs];
        m.first.add(s.corrected->xt_deg);
        m.second.add(s.corrected->yt_deg);
        hx.add(s.corrected->xt_deg);
        hy.add(s.corrected->yt_deg);
      }
      auto check = [&](const plumb::storage::RollupRow& row, const Agg& x, const Agg& y) {
        const bool ok = row.corrected_count == x.n && row.count == x.n &&
                        std::fabs(row.xt.mean_deg - x.sum / static_cast<double>(x.n)) <= 1e-6 &&
                        std::fabs(row.yt.mean_deg - y.sum / static_cast<double>(y.n)) <= 1e-6 &&
                        std::fabs(row.xt.min_deg - x.min) <= 1e-6 &&
                        std::fabs(row.xt.max_deg - x.max) <= 1e-6 &&
                        std::fabs(row.yt.min_deg - y.min) <= 1e-6 &&
                        std::fabs(row.yt.max_deg - y.max) <= 1e-6;
        if (!ok && ++bad_rollups <= 5) {
          ADD_FAILURE() << "rollup " << row.period_s << " s at " << row.start_utc_ns << ": n "
                        << row.corrected_count << " vs " << x.n << ", xt mean " << row.xt.mean_deg
                        << " vs " << x.sum / static_cast<double>(x.n);
        }
      };
      auto mins = rd->rollups("jy1", 60, h, h + kHourNs);
      ASSERT_TRUE(mins) << mins.error().message;
      EXPECT_EQ(mins->size(), minutes.size());
      for (const auto& row : *mins) {
        const auto it = minutes.find(row.start_utc_ns);
        if (it == minutes.end()) {
          ++bad_rollups;
          continue;
        }
        check(row, it->second.first, it->second.second);
      }
      auto hours = rd->rollups("jy1", 3600, h, h + 1);
      ASSERT_TRUE(hours) << hours.error().message;
      if (hx.n == 0) continue;
      ASSERT_EQ(hours->size(), 1u) << "hour " << h;
      check(hours->front(), hx, hy);
      EXPECT_NEAR(hours->front().xt.mean_deg - hour_xt_before.at(h), kOffsetXDeg, 1e-5);
    }
    EXPECT_EQ(seen, kHistory);
    EXPECT_EQ(bad, 0);
    EXPECT_EQ(bad_rollups, 0);
  }

  // (c) polling during the job: the worst gap between consecutive stored samples of each
  // polled sensor over [started, finished] (and the samples just outside it).
  const std::int64_t bound_ns = (kPollIntervalMs + kResponseTimeoutMs) * 1'000'000;
  {
    const auto until = std::chrono::steady_clock::now() + 30s;
    while (std::chrono::steady_clock::now() < until &&
           !(stored_after("jy1", job.updated_utc_ns) && stored_after("jy2", job.updated_utc_ns)))
      std::this_thread::sleep_for(100ms);
  }
  auto rd = plumb::storage::Reader::open(db);
  ASSERT_TRUE(rd);
  for (const char* sensor : {"jy1", "jy2"}) {
    auto rows = rd->samples(sensor, job.started_utc_ns - 10 * kSecondNs,
                            job.updated_utc_ns + 10 * kSecondNs);
    ASSERT_TRUE(rows) << rows.error().message;
    std::int64_t worst = 0, pairs = 0;
    for (std::size_t k = 1; k < rows->size(); ++k) {
      const std::int64_t a = (*rows)[k - 1].sample.time.utc_ns, b = (*rows)[k].sample.time.utc_ns;
      if (b < job.started_utc_ns || a > job.updated_utc_ns) continue;
      worst = std::max(worst, b - a);
      ++pairs;
    }
    std::fprintf(stderr,
                 "reprocess e2e: %s: %lld samples re-corrected in %.1f s (load %.1f s, job %.1f s "
                 "by plumbctl), worst gap %.0f ms over %lld polls (bound %lld ms)\n",
                 sensor, static_cast<long long>(job.done_rows),
                 static_cast<double>(job.updated_utc_ns - job.started_utc_ns) / 1e9, load_s, job_s,
                 static_cast<double>(worst) / 1e6, static_cast<long long>(pairs),
                 static_cast<long long>(bound_ns / 1'000'000));
    EXPECT_GE(pairs, 2) << sensor;
    EXPECT_LE(worst, bound_ns) << sensor;
  }
  // (d) memory: a million rows read and rewritten went through SQLite's page caches, which
  // stay within the daemon's heap bound (docs/storage.md "Memory"; issue 17 item 10).
  {
    auto st = request(dir / "plumbd.sock", "status", {}, 5s);
    ASSERT_TRUE(st && st->value("ok", false));
    const auto& m = (*st)["result"]["memory"];
    const auto limit = m["sqlite_heap_limit_bytes"].get<std::int64_t>();
    const auto used = m["sqlite_heap_bytes"].get<std::int64_t>();
    std::fprintf(stderr, "reprocess e2e: SQLite heap %lld of %lld bytes, RSS %lld kB\n",
                 static_cast<long long>(used), static_cast<long long>(limit),
                 static_cast<long long>(m["rss_kb"].get<std::int64_t>()));
    EXPECT_EQ(limit, 2 * 1024 * 1024);
    EXPECT_GT(used, 0);
    // "Soft": SQLite may pass it by what one statement holds at once; 25 % is far below the
    // 5 MiB the per-connection caches alone would allow.
    EXPECT_LE(used, limit + limit / 4) << m.dump();
  }
  EXPECT_EQ(daemon.stop(), 0) << read_file(dir / "d.err");
}

}  // namespace
