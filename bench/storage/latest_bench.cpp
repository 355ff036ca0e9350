// SPDX-License-Identifier: Apache-2.0
// Reader::latest on a large time-clustered database: the unbounded backward scan used
// before (docs/storage.md §5) against the bounded latest(), in the same run.
//
// plumb_latest_bench [--dir D] [--days N] [--sensors S] [--reuse]
// The database (S polled sensors at 1 Hz for N days, one sensor silent after the first hour,
// one configured but never sampled) is generated with BulkLoader; results in bench/README.md.
#include <spdlog/spdlog.h>
#include <sqlite3.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "plumb/storage/bulk.hpp"
#include "plumb/storage/reader.hpp"

namespace {

using namespace plumb::storage;
using Clock = std::chrono::steady_clock;
constexpr std::int64_t kNsPerS = 1'000'000'000;
constexpr std::int64_t kT0 = 1'735'689'600LL * kNsPerS;  // 2025-01-01T00:00:00Z

// The query latest() ran before this change (storage/src/reader.cpp, kSampleSelect).
constexpr const char* kOldLatest =
    "SELECT s.utc_ns, s.utc_ns - b.utc_minus_mono_ns - s.mono_d_ns, b.boot_id, s.x_udeg, "
    "s.y_udeg, s.xt_udeg, s.yt_udeg, s.tilt_udeg, s.az_cdeg, s.temp_cc, s.quality, s.cal, "
    "b.id, s.sensor FROM samples s JOIN boots b ON b.id = s.boot "
    "WHERE s.sensor=(SELECT id FROM sensors WHERE name=?1) ORDER BY s.utc_ns DESC LIMIT 1";

Sample synth(const std::string& sensor, int k, std::int64_t i) {
  Sample s;
  s.sensor_id = sensor;
  s.time.utc_ns = kT0 + i * kNsPerS + k * 1'000'000;
  s.time.mono_ns = s.time.utc_ns - kT0 + 12 * kNsPerS;
  const double day = static_cast<double>(i) / 86400.0;
  s.x_deg = 0.35 + 0.002 * std::sin(day * 6.283) + 1e-5 * static_cast<double>(i % 17);
  s.y_deg = -0.12 + 0.001 * std::cos(day * 6.283);
  s.temperature_c = 15.0 + 8.0 * std::sin(day * 6.283);
  return s;
}

struct Timing {
  double median_ms = 0;
  double max_ms = 0;
  std::int64_t utc_ns = -1;  // the answer (-1 = none)
};

template <class F>
Timing time_it(int reps, F&& f) {
  std::vector<double> ms;
  Timing t;
  for (int r = 0; r < reps; ++r) {
    const auto t0 = Clock::now();
    t.utc_ns = f();
    ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
  }
  std::sort(ms.begin(), ms.end());
  t.median_ms = ms[ms.size() / 2];
  t.max_ms = ms.back();
  return t;
}

}  // namespace

int main(int argc, char** argv) {
  std::filesystem::path dir = "/tmp/plumb-latest-bench";
  double days = 7.5;
  int sensors = 8;
  bool reuse = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string { return i + 1 < argc ? argv[++i] : ""; };
    if (a == "--dir") {
      dir = next();
    } else if (a == "--days") {
      days = std::stod(next());
    } else if (a == "--sensors") {
      sensors = std::stoi(next());
    } else if (a == "--reuse") {
      reuse = true;
    } else {
      spdlog::error("unknown argument {}", a);
      return 2;
    }
  }
  std::filesystem::create_directories(dir);
  const auto db = dir / "latest.db";
  const auto n = static_cast<std::int64_t>(days * 86400.0);
  if (!reuse || !std::filesystem::exists(db)) {
    std::filesystem::remove(db);
    const auto t0 = Clock::now();
    auto bulk = BulkLoader::open(db, "bench");
    if (!bulk) {
      spdlog::error("{}", bulk.error().message);
      return 1;
    }
    std::vector<std::string> names;
    for (int k = 0; k < sensors; ++k) names.push_back("tower-a/level-" + std::to_string(k + 1));
    for (std::int64_t i = 0; i < n; ++i) {
      for (int k = 0; k < sensors; ++k) {
        if (auto st = (*bulk)->add(synth(names[static_cast<std::size_t>(k)], k, i)); !st) {
          spdlog::error("{}", st.error().message);
          return 1;
        }
      }
      if (i < 3600) (void)(*bulk)->add(synth("tower-a/silent", sensors, i));
    }
    if (auto st = (*bulk)->finish(); !st) {
      spdlog::error("{}", st.error().message);
      return 1;
    }
    bulk->reset();
    sqlite3* h = nullptr;
    sqlite3_open(db.c_str(), &h);
    sqlite3_exec(h, "INSERT INTO sensors(name) VALUES('tower-a/spare')", nullptr, nullptr, nullptr);
    sqlite3_close(h);
    spdlog::info("loaded {} rows in {:.1f} s", n * sensors + 3600,
                 std::chrono::duration<double>(Clock::now() - t0).count());
  }
  sqlite3* h = nullptr;
  sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READONLY, nullptr);
  auto reader = Reader::open(db);
  if (!reader) {
    spdlog::error("{}", reader.error().message);
    return 1;
  }
  std::printf("%lld rows (%d sensors x %.1f days at 1 Hz + 3600), file %.0f MB\n",
              static_cast<long long>(n * sensors + 3600), sensors, days,
              static_cast<double>(std::filesystem::file_size(db)) / 1e6);
  std::printf("%-22s %12s %12s %12s %12s %s\n", "sensor", "before med", "before max", "after med",
              "after max", "same answer");
  for (const char* name : {"tower-a/level-1", "tower-a/silent", "tower-a/spare"}) {
    sqlite3_stmt* st = nullptr;
    sqlite3_prepare_v2(h, kOldLatest, -1, &st, nullptr);
    const Timing before = time_it(3, [&] {
      sqlite3_reset(st);
      sqlite3_bind_text(st, 1, name, -1, SQLITE_STATIC);
      return sqlite3_step(st) == SQLITE_ROW ? sqlite3_column_int64(st, 0) : std::int64_t{-1};
    });
    sqlite3_finalize(st);
    const Timing after = time_it(200, [&] {
      auto got = reader->latest(name);
      return got && *got ? (**got).sample.time.utc_ns : std::int64_t{-1};
    });
    std::printf("%-22s %10.3f ms %10.3f ms %10.3f ms %10.3f ms %s\n", name, before.median_ms,
                before.max_ms, after.median_ms, after.max_ms,
                before.utc_ns == after.utc_ns ? "yes" : "NO");
  }
  sqlite3_close(h);
  return 0;
}
