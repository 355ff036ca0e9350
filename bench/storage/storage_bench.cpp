// SPDX-License-Identifier: Apache-2.0
// Storage benchmark: batched vs per-sample ingest, history latency vs span, bytes per row.
//
// plumb_storage_bench [--dir D] [--days N] [--sensors S] [--ingest-samples K]
//                     [--no-vacuum] [--skip-ingest] [--skip-query]
// The query database (N days of 1 Hz data for S sensors) is generated with BulkLoader;
// 365 days x 8 sensors is 252M rows (~12 GB), so the default is smaller.
#include <spdlog/spdlog.h>
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "plumb/storage/bulk.hpp"
#include "plumb/storage/reader.hpp"
#include "plumb/storage/writer.hpp"

namespace {

using namespace plumb::storage;
using Clock = std::chrono::steady_clock;
constexpr std::int64_t kNsPerS = 1'000'000'000;
constexpr std::int64_t kT0 = 1'735'689'600LL * kNsPerS;  // 2025-01-01T00:00:00Z

double cpu_seconds() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
         static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec) * 1e-6;
}

double thread_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

// A plausible 1 Hz reading: slow drift plus noise, temperature cycle, calibration 1.
Sample synth(int sensor, std::int64_t i, std::mt19937_64& rng) {
  std::normal_distribution<double> noise(0.0, 0.0005);
  Sample s;
  s.sensor_id = "tower-a/level-" + std::to_string(sensor + 1);
  s.time.utc_ns = kT0 + i * kNsPerS + sensor * 1'000'000;
  // Monotonic clock read next to the wall clock: a fixed offset plus read jitter.
  s.time.mono_ns = s.time.utc_ns - kT0 + 12 * kNsPerS + static_cast<std::int64_t>(rng() % 2000);
  const double day = static_cast<double>(i) / 86400.0;
  s.x_deg = 0.35 + 0.002 * std::sin(day * 6.283) + noise(rng);
  s.y_deg = -0.12 + 0.001 * std::cos(day * 6.283) + noise(rng);
  CorrectedTilt c;
  c.xt_deg = s.x_deg - 0.0978;
  c.yt_deg = s.y_deg + 0.2199;
  c.tilt_deg = std::hypot(c.xt_deg, c.yt_deg);
  c.lean_azimuth_deg =
      std::fmod(std::atan2(c.yt_deg, c.xt_deg) * 57.29577951308232 + 360.0 + 40.0, 360.0);
  c.calibration_id = 1;
  s.corrected = c;
  s.temperature_c = 15.0 + 8.0 * std::sin(day * 6.283);
  return s;
}

// Enqueues n samples as fast as the writer takes them; returns samples/s to acknowledgement.
bool g_sync_off = false;  // --sync-off: diagnosis only (how much of the time is fsync)

double ingest(const std::filesystem::path& db, std::size_t batch, std::int64_t n, int sensors) {
  std::filesystem::remove(db);
  WriterOptions o;
  o.db_path = db;
  o.batch_max_items = batch;
  o.batch_max_delay = std::chrono::milliseconds(200);
  o.boot_id = "bench";
  o.synchronous_full = !g_sync_off;
  o.retention.raw_keep_s = 0;
  o.retention.minute_keep_s = 0;
  auto w = Writer::start(o);
  std::mt19937_64 rng(1);
  std::vector<Sample> samples;
  samples.reserve(static_cast<std::size_t>(n));
  for (std::int64_t i = 0; i < n; ++i)
    samples.push_back(synth(static_cast<int>(i % sensors), i / sensors, rng));
  std::this_thread::sleep_for(std::chrono::milliseconds(100));  // let the writer open the file
  const auto t0 = Clock::now();
  const double cpu0 = cpu_seconds();
  std::uint64_t last = 0;
  for (auto& s : samples) {
    std::uint64_t seq;
    while ((seq = w->enqueue(s)) == 0) std::this_thread::sleep_for(std::chrono::microseconds(500));
    last = seq;
  }
  while (!w->wait_committed(last, std::chrono::seconds(1))) {
  }
  const double secs = seconds_since(t0);
  const double cpu = cpu_seconds() - cpu0;
  const auto st = w->stats();
  spdlog::info(
      "ingest batch={} n={} -> {:.0f} samples/s wall ({:.2f} s, {} commits, {} refused while "
      "the buffer was full); {:.0f} samples per CPU-second of the process",
      batch, n, static_cast<double>(n) / secs, secs, st.batches, st.overflowed,
      static_cast<double>(n) / cpu);
  return static_cast<double>(n) / secs;
}

struct Latency {
  double median_ms, p95_ms, max_ms;
};

Latency measure(std::vector<double> ms) {
  std::sort(ms.begin(), ms.end());
  return {ms[ms.size() / 2], ms[std::min(ms.size() - 1, ms.size() * 95 / 100)], ms.back()};
}

}  // namespace

int main(int argc, char** argv) {
  std::filesystem::path dir = "/tmp/plumb-storage-bench";
  std::int64_t days = 30;
  int sensors = 8;
  std::int64_t ingest_n = 400'000;
  std::size_t batch = 10'000;
  bool vacuum = true, do_ingest = true, do_query = true, regenerate = true;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string { return i + 1 < argc ? argv[++i] : ""; };
    if (a == "--dir")
      dir = next();
    else if (a == "--days")
      days = std::stoll(next());
    else if (a == "--sensors")
      sensors = std::stoi(next());
    else if (a == "--ingest-samples")
      ingest_n = std::stoll(next());
    else if (a == "--no-vacuum")
      vacuum = false;
    else if (a == "--sync-off")
      g_sync_off = true;
    else if (a == "--batch")
      batch = std::stoul(next());
    else if (a == "--skip-ingest")
      do_ingest = false;
    else if (a == "--skip-query")
      do_query = false;
    else if (a == "--reuse")
      regenerate = false;
    else {
      spdlog::error("unknown argument {}", a);
      return 2;
    }
  }
  std::filesystem::create_directories(dir);
  if (do_ingest) {
    const double batched = ingest(dir / "ingest.db", batch, ingest_n, sensors);
    const double single =
        ingest(dir / "ingest1.db", 1, std::min<std::int64_t>(ingest_n, 3000), sensors);
    spdlog::info(
        "RESULT ingest batched {:.0f} samples/s, one transaction per sample {:.0f} samples/s "
        "(x{:.0f})",
        batched, single, batched / single);
  }
  if (!do_query) return 0;
  const auto db = dir / ("query-" + std::to_string(days) + "d.db");
  if (regenerate || !std::filesystem::exists(db)) {
    for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(db.string() + suffix);
    auto loader = BulkLoader::open(db, "bench");
    if (!loader) {
      spdlog::error("{}", loader.error().message);
      return 1;
    }
    std::mt19937_64 rng(2);
    const auto t0 = Clock::now();
    const std::int64_t seconds = days * 86400;
    for (std::int64_t i = 0; i < seconds; ++i) {
      for (int s = 0; s < sensors; ++s) {
        if (auto st = (*loader)->add(synth(s, i, rng)); !st) {
          spdlog::error("{}", st.error().message);
          return 1;
        }
      }
      if (i % (86400 * 10) == 0 && i > 0) {
        spdlog::info("generated {} days ({:.0f} rows/s)", i / 86400,
                     static_cast<double>(i * sensors) / seconds_since(t0));
      }
    }
    if (auto st = (*loader)->finish(); !st) {
      spdlog::error("{}", st.error().message);
      return 1;
    }
    spdlog::info("generated {} rows in {:.0f} s", seconds * sensors, seconds_since(t0));
  }
  auto r = Reader::open(db);
  if (!r) return 1;
  if (vacuum) {
    auto rw = Db::open(db.string(), SQLITE_OPEN_READWRITE);
    const auto t0 = Clock::now();
    (void)rw->exec("VACUUM");
    spdlog::info("VACUUM {:.0f} s", seconds_since(t0));
  }
  const auto rows = *r->db().query_int("SELECT count(*) FROM samples");
  const auto sample_bytes =
      *r->db().query_int("SELECT sum(pgsize) FROM dbstat WHERE name='samples'");
  const auto file_bytes = static_cast<std::int64_t>(std::filesystem::file_size(db));
  const auto rollup_bytes =
      *r->db().query_int("SELECT sum(pgsize) FROM dbstat WHERE name='rollups'");
  spdlog::info(
      "RESULT rows {}: samples table (its primary key is the only index) {:.1f} bytes/row; "
      "rollups {:.1f} MB; whole file {:.1f} bytes/row{}",
      rows, static_cast<double>(sample_bytes) / static_cast<double>(rows),
      static_cast<double>(rollup_bytes) / 1e6,
      static_cast<double>(file_bytes) / static_cast<double>(rows), vacuum ? " (after VACUUM)" : "");
  const std::int64_t end = kT0 + days * 86400 * kNsPerS;
  std::mt19937 rng(3);
  for (const std::int64_t span_days : {1LL, 30LL, 365LL}) {
    if (span_days > days) continue;
    std::vector<double> ms, cpu_ms;
    std::size_t points = 0;
    HistorySource src = HistorySource::raw;
    for (int k = 0; k < 30; ++k) {
      const std::string sensor =
          "tower-a/level-" +
          std::to_string(1 + static_cast<int>(rng() % static_cast<unsigned>(sensors)));
      const std::int64_t slack = (days - span_days) * 86400 * kNsPerS;
      const std::int64_t from =
          end - span_days * 86400 * kNsPerS -
          (slack > 0
               ? static_cast<std::int64_t>(rng() % static_cast<unsigned>(slack / kNsPerS)) * kNsPerS
               : 0);
      const auto t0 = Clock::now();
      const double c0 = thread_cpu_ms();
      auto h = r->history(sensor, from, from + span_days * 86400 * kNsPerS, 1000);
      ms.push_back(seconds_since(t0) * 1e3);
      cpu_ms.push_back(thread_cpu_ms() - c0);
      if (!h) {
        spdlog::error("{}", h.error().message);
        return 1;
      }
      points = h->points.size();
      src = h->source;
    }
    const Latency l = measure(ms);
    const Latency c = measure(cpu_ms);
    spdlog::info(
        "RESULT history 1000 points over {} d of {} d: {} points from {}, wall median {:.2f} ms, "
        "p95 {:.2f} ms, max {:.2f} ms; CPU median {:.2f} ms, max {:.2f} ms (30 queries)",
        span_days, days, points, to_string(src), l.median_ms, l.p95_ms, l.max_ms, c.median_ms,
        c.max_ms);
  }
  {
    std::vector<double> ms;
    for (int k = 0; k < 30; ++k) {
      const auto t0 = Clock::now();
      (void)r->latest("tower-a/level-1");
      ms.push_back(seconds_since(t0) * 1e3);
    }
    const Latency l = measure(ms);
    spdlog::info("RESULT latest sample: median {:.3f} ms, max {:.3f} ms", l.median_ms, l.max_ms);
  }
  return 0;
}
