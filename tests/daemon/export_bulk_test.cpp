// SPDX-License-Identifier: Apache-2.0
// Issue 13: `plumbctl export` of more than 100,000 rows (docs/protocol.md "Export"). The real
// plumbd's database is pre-filled (BulkLoader, the writer's encoding) with 150,007 samples of
// "jy" at 1 Hz (not a whole number of pages: the last page is short), then plumbd (polling
// plumbsim) serves them through the real plumbctl in pages of 10,000, once as --csv and once
// as --jsonl. Checked for each: the exact row count, the first and last keys (utc_ns), times
// strictly increasing (so no sample repeats across the 16 pages, and none is missing: every
// time is the one expected), the values each was stored with; the daemon's RSS stays bounded
// while it serves them (a page at a time: the whole export is about 50 MB of JSON); the
// daemon keeps answering meanwhile. Under AddressSanitizer (slower, and its quarantine makes
// RSS meaningless) the history is 110,007 samples and RSS is not checked.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "bulk_history.hpp"
#include "daemon_fixture.hpp"
#include "plumb/time.hpp"
#include "plumb/time_text.hpp"

namespace {

using plumb::testing::TempDir;
using namespace std::chrono_literals;

#if defined(__SANITIZE_ADDRESS__)
constexpr std::int64_t kRows = 110'007;
constexpr bool kCheckRss = false;
#else
constexpr std::int64_t kRows = 150'007;
constexpr bool kCheckRss = true;
#endif
constexpr std::int64_t kSecondNs = 1'000'000'000;
constexpr std::int64_t kHourNs = 3600 * kSecondNs;
// The growth of plumbd's RSS allowed while it serves the export. Measured +23.9 MB at pages
// of 10,000 (a page as rows, as JSON text of about 3.5 MB and in the socket's send buffer,
// the reader's SQLite cache, the worker threads' malloc arenas); served at once, the 150,007
// rows would be over 70 MB (about 50 MB of JSON plus the rows themselves).
constexpr long kRssGrowthBoundKb = 32 * 1024;

// The raw history of jy (tests/support/bulk_history.hpp).
double raw_x(std::int64_t i) { return plumb::testing::history_x_deg(i); }
double raw_y(std::int64_t i) { return plumb::testing::history_y_deg(i); }

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> f;
  std::size_t a = 0;
  for (;;) {
    const auto b = line.find(',', a);
    f.push_back(line.substr(a, b == std::string::npos ? std::string::npos : b - a));
    if (b == std::string::npos) return f;
    a = b + 1;
  }
}

std::string config_text(const TempDir& dir) {
  using namespace plumb::testing;
  return tower_toml("export") + modbus_bus_toml(dir / "bus/bus0") + sensor_toml("jy", 1) +
         storage_socket_toml(dir / "state/plumb.db", dir / "plumbd.sock",
                             "durability_window_s = 1\n");
}

// One exported row, from a CSV line or a JSON line.
struct Row {
  bool parsed = false;
  std::int64_t utc_ns = 0;
  std::string utc, boot_id, sensor;
  double x_deg = 0.0, y_deg = 0.0;
};

Row csv_row(const std::string& line) {
  Row r;
  const auto f = split(line);
  if (f.size() != 14) return r;
  r.utc = f[0];
  r.utc_ns = std::stoll(f[1]);
  r.boot_id = f[3];
  r.sensor = f[4];
  r.x_deg = std::stod(f[5]);
  r.y_deg = std::stod(f[6]);
  r.parsed = true;
  return r;
}

Row jsonl_row(const std::string& line) {
  Row r;
  const auto j = nlohmann::json::parse(line, nullptr, false);
  if (!j.is_object() || !j["utc_ns"].is_number_integer() || !j["x_deg"].is_number() ||
      !j["y_deg"].is_number() || !j["utc"].is_string() || !j["boot_id"].is_string() ||
      !j["sensor"].is_string() || !j["mono_ns"].is_number_integer())
    return r;
  r.utc_ns = j["utc_ns"].get<std::int64_t>();
  r.utc = j["utc"].get<std::string>();
  r.boot_id = j["boot_id"].get<std::string>();
  r.sensor = j["sensor"].get<std::string>();
  r.x_deg = j["x_deg"].get<double>();
  r.y_deg = j["y_deg"].get<double>();
  r.parsed = true;
  return r;
}

// What an export printed, against the loaded history (sample i at start_ns + i s).
struct Tally {
  std::int64_t rows = 0;
  std::int64_t first_ns = -1, last_ns = -1;
  std::int64_t not_increasing = 0;  // a time not after the one before: a repeat across pages
  std::int64_t wrong = 0;           // a row that is not the history's next sample
};

Tally tally(std::istream& in, Row (*parse)(const std::string&), std::int64_t start_ns,
            const std::string& what) {
  Tally t;
  std::string line;
  while (std::getline(in, line)) {
    const Row r = parse(line);
    const std::int64_t i = t.rows++;
    const std::int64_t want_ns = start_ns + i * kSecondNs;
    if (r.parsed && t.last_ns >= 0 && r.utc_ns <= t.last_ns) ++t.not_increasing;
    const bool ok = r.parsed && r.utc_ns == want_ns &&
                    r.utc == plumb::format_rfc3339_utc_ms(want_ns) && r.boot_id == "bulk-boot" &&
                    r.sensor == "jy" && std::fabs(r.x_deg - raw_x(i)) < 1e-9 &&
                    std::fabs(r.y_deg - raw_y(i)) < 1e-9;
    if (!ok && t.wrong++ < 5) ADD_FAILURE() << what << " row " << i << ": " << line;
    if (r.parsed) {
      if (t.first_ns < 0) t.first_ns = r.utc_ns;
      t.last_ns = r.utc_ns;
    }
  }
  return t;
}

TEST(ExportBulk, MoreThan100kRowsEachExactlyOnceInOrderWithBoundedRss) {
  TempDir dir;
  std::system(("mkdir -p '" + dir / "state" + "' '" + dir / "bus" + "'").c_str());

  // The history ends two hours before now (no live sample in it).
  const std::int64_t end_ns = (plumb::utc_ns() / kHourNs - 2) * kHourNs;
  const std::int64_t start_ns = end_ns - kRows * kSecondNs;
  const std::int64_t last_ns = end_ns - kSecondNs;
  const auto load_begin = std::chrono::steady_clock::now();
  ASSERT_EQ(plumb::testing::load_history(dir / "state/plumb.db", "jy", start_ns, kRows), "");
  const double load_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - load_begin).count();

  std::ofstream(dir / "scenario.json") << plumb::testing::kScenario;
  std::ofstream(dir / "plumbd.toml") << config_text(dir);
  plumb::testing::SimProcess sim(dir, dir / "scenario.json");
  ASSERT_TRUE(sim.ready()) << sim.err();
  plumb::testing::DaemonProcess daemon(dir, dir / "plumbd.toml");
  const std::string sock = dir / "plumbd.sock";
  ASSERT_TRUE(plumb::testing::wait_latest(sock, 60s)) << plumb::testing::read_file(dir / "d.err");

  // plumbd's RSS sampled every 20 ms while plumbctl exports; status asked meanwhile.
  const pid_t pid = daemon.pid();
  const long base_kb = plumb::testing::status_kb(pid, "VmRSS");
  std::atomic<bool> done{false};
  std::atomic<long> peak_kb{base_kb};
  std::atomic<int> status_ok{0};
  std::thread sampler([&] {
    while (!done.load()) {
      peak_kb = std::max(peak_kb.load(), plumb::testing::status_kb(pid, "VmRSS"));
      if (auto r = plumb::testing::request(sock, "status", {}, 5s); r && r->value("ok", false))
        ++status_ok;
      std::this_thread::sleep_for(20ms);
    }
  });
  // plumbctl export jy over the whole history (`--to` exclusive: 1 s after the last sample).
  auto run_export = [&](const std::string& format, const std::string& out, double& took_s) {
    const std::string cmd = "'" + std::string(PLUMBCTL_PATH) + "' export jy --from '" +
                            plumb::format_rfc3339_utc_ms(start_ns) + "' --to '" +
                            plumb::format_rfc3339_utc_ms(end_ns) + "' --page 10000 " + format +
                            " --socket '" + sock + "' > '" + out + "' 2> '" + dir / "export.err" +
                            "'";
    const auto begin = std::chrono::steady_clock::now();
    const int st = std::system(cmd.c_str());
    took_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  };
  double csv_s = 0.0, jsonl_s = 0.0;
  const int csv_rc = run_export("--csv", dir / "export.csv", csv_s);
  const std::string csv_err = plumb::testing::read_file(dir / "export.err");
  const int jsonl_rc = run_export("--jsonl", dir / "export.jsonl", jsonl_s);
  done = true;
  sampler.join();
  ASSERT_EQ(csv_rc, 0) << csv_err;
  ASSERT_EQ(jsonl_rc, 0) << plumb::testing::read_file(dir / "export.err");

  std::istringstream csv(plumb::testing::read_file(dir / "export.csv"));
  std::string header;
  ASSERT_TRUE(std::getline(csv, header));
  EXPECT_EQ(header.rfind("utc,utc_ns,mono_ns,boot_id,sensor_id,", 0), 0u) << header;
  std::istringstream jsonl(plumb::testing::read_file(dir / "export.jsonl"));
  for (auto [what, t] : {std::pair{"csv", tally(csv, csv_row, start_ns, "csv")},
                         std::pair{"jsonl", tally(jsonl, jsonl_row, start_ns, "jsonl")}}) {
    EXPECT_EQ(t.rows, kRows) << what << ": rows exported";
    EXPECT_EQ(t.first_ns, start_ns) << what << ": the first key";
    EXPECT_EQ(t.last_ns, last_ns) << what << ": the last key";
    EXPECT_EQ(t.not_increasing, 0) << what << ": times not strictly increasing (repeats)";
    EXPECT_EQ(t.wrong, 0) << what << ": rows that are not the stored sample";
  }
  EXPECT_GT(status_ok.load(), 0) << "status was not answered during the exports";

  const long growth_kb = peak_kb.load() - base_kb;
  std::fprintf(stderr,
               "export bulk: %lld rows loaded in %.1f s, exported as CSV in %.1f s and as JSON "
               "lines in %.1f s; plumbd RSS %ld kB before, peak %ld kB (+%ld kB)\n",
               static_cast<long long>(kRows), load_s, csv_s, jsonl_s, base_kb, peak_kb.load(),
               growth_kb);
  RecordProperty("csv_s", std::to_string(csv_s));
  RecordProperty("jsonl_s", std::to_string(jsonl_s));
  RecordProperty("rss_growth_kb", std::to_string(growth_kb));
  if (kCheckRss) {
    EXPECT_LT(growth_kb, kRssGrowthBoundKb);
  }
  EXPECT_EQ(daemon.stop(20s), 0) << plumb::testing::read_file(dir / "d.err");
}

}  // namespace
