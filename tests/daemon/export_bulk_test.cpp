// SPDX-License-Identifier: Apache-2.0
// Issue 13: `plumbctl export` of more than 100,000 rows (docs/protocol.md "Export"). The real
// plumbd's database is pre-filled (BulkLoader, the writer's encoding) with 150,000 samples of
// "jy" at 1 Hz, then plumbd (polling plumbsim) serves them through the real plumbctl in pages
// of 10,000. Checked: every stored sample comes out exactly once, in time order, with the
// values it was stored with; the daemon's RSS stays bounded while it serves them (a page at a
// time: the whole export is about 50 MB of JSON); the daemon keeps answering meanwhile.
// Under AddressSanitizer (slower, and its quarantine makes RSS meaningless) the history is
// 110,000 samples and RSS is not checked.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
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
constexpr std::int64_t kRows = 110'000;
constexpr bool kCheckRss = false;
#else
constexpr std::int64_t kRows = 150'000;
constexpr bool kCheckRss = true;
#endif
constexpr std::int64_t kSecondNs = 1'000'000'000;
constexpr std::int64_t kHourNs = 3600 * kSecondNs;
// The growth of plumbd's RSS allowed while it serves the export. Measured +23.9 MB at pages
// of 10,000 (a page as rows, as JSON text of about 3.5 MB and in the socket's send buffer,
// the reader's SQLite cache, the worker threads' malloc arenas); served at once, the 150,000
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

TEST(ExportBulk, MoreThan100kRowsEachExactlyOnceInOrderWithBoundedRss) {
  TempDir dir;
  std::system(("mkdir -p '" + dir / "state" + "' '" + dir / "bus" + "'").c_str());

  // The history ends on an hour boundary two hours before now (no live sample in it).
  const std::int64_t end_ns = (plumb::utc_ns() / kHourNs - 2) * kHourNs;
  const std::int64_t start_ns = end_ns - kRows * kSecondNs;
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
  const std::string out = dir / "export.csv";
  const std::string cmd = "'" + std::string(PLUMBCTL_PATH) + "' export jy --from '" +
                          plumb::format_rfc3339_utc_ms(start_ns) + "' --to '" +
                          plumb::format_rfc3339_utc_ms(end_ns) + "' --page 10000 --csv --socket '" +
                          sock + "' > '" + out + "' 2> '" + dir / "export.err" + "'";
  const auto export_begin = std::chrono::steady_clock::now();
  const int st = std::system(cmd.c_str());
  const double export_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - export_begin).count();
  done = true;
  sampler.join();
  ASSERT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0)
      << plumb::testing::read_file(dir / "export.err");

  std::istringstream in(plumb::testing::read_file(out));
  std::string line;
  ASSERT_TRUE(std::getline(in, line));
  EXPECT_EQ(line.rfind("utc,utc_ns,mono_ns,boot_id,sensor_id,", 0), 0u) << line;
  std::int64_t i = 0, bad = 0;
  while (std::getline(in, line)) {
    const auto f = split(line);
    const std::int64_t want_ns = start_ns + i * kSecondNs;
    const bool ok = f.size() == 14 && std::stoll(f[1]) == want_ns &&
                    f[0] == plumb::format_rfc3339_utc_ms(want_ns) && f[3] == "bulk-boot" &&
                    f[4] == "jy" && std::fabs(std::stod(f[5]) - raw_x(i)) < 1e-9 &&
                    std::fabs(std::stod(f[6]) - raw_y(i)) < 1e-9;
    if (!ok && bad++ < 5) {
      ADD_FAILURE() << "row " << i << ": " << line;
    }
    ++i;
  }
  EXPECT_EQ(bad, 0);
  EXPECT_EQ(i, kRows) << "rows exported";
  EXPECT_GT(status_ok.load(), 0) << "status was not answered during the export";

  const long growth_kb = peak_kb.load() - base_kb;
  std::fprintf(stderr,
               "export bulk: %lld rows loaded in %.1f s, exported in %.1f s; plumbd RSS %ld kB "
               "before, peak %ld kB (+%ld kB)\n",
               static_cast<long long>(kRows), load_s, export_s, base_kb, peak_kb.load(), growth_kb);
  RecordProperty("export_s", std::to_string(export_s));
  RecordProperty("rss_growth_kb", std::to_string(growth_kb));
  if (kCheckRss) {
    EXPECT_LT(growth_kb, kRssGrowthBoundKb);
  }
  EXPECT_EQ(daemon.stop(20s), 0) << plumb::testing::read_file(dir / "d.err");
}

}  // namespace
