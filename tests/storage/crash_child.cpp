// SPDX-License-Identifier: Apache-2.0
// Crash-test child: writes samples continuously and reports each acknowledgement on fd 3.
//
// Usage: plumb_storage_crash_child DB RUN. Sample seq of run RUN has utc_ns =
// kBase + RUN * 1e12 + seq * 1e6. After each COMMIT the new committed sequence number is
// written to fd 3 as 8 raw bytes, so the parent knows what was acknowledged before SIGKILL.
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <string>
#include <thread>

#include "plumb/storage/writer.hpp"

int main(int argc, char** argv) {
  using namespace plumb::storage;
  if (argc != 3) return 2;
  spdlog::set_level(spdlog::level::warn);
  const std::int64_t run = std::atoll(argv[2]);
  constexpr std::int64_t kBase = 1'765'000'000'000'000'000;
  WriterOptions o;
  o.db_path = argv[1];
  o.batch_max_items = 64;
  o.batch_max_delay = std::chrono::milliseconds(2);
  o.boot_id = "crash-boot";
  o.export_calibrations_json = false;
  o.retention.raw_keep_s = 0;  // test data is dated 2025
  auto w = Writer::start(o);
  w->set_ack_callback([](std::uint64_t seq) {
    // write(2) of 8 bytes to a pipe is atomic (PIPE_BUF); nothing is buffered in-process.
    [[maybe_unused]] const auto n = ::write(3, &seq, sizeof seq);
  });
  for (std::int64_t i = 1;; ++i) {
    Sample s;
    s.sensor_id = "crash";
    s.time.utc_ns = kBase + run * 1'000'000'000'000 + i * 1'000'000;
    s.time.mono_ns = i * 1'000'000;
    s.x_deg = 0.001 * static_cast<double>(i % 1000);
    s.y_deg = -0.002 * static_cast<double>(i % 500);
    s.corrected = CorrectedTilt{s.x_deg, s.y_deg, 0.1, 45.0, 1};
    s.temperature_c = 20.0;
    if (w->enqueue(std::move(s)) != static_cast<std::uint64_t>(i)) return 3;
    if (i % 500 == 0) {
      Event e;
      e.time = plumb::now();
      e.kind = EventKind::storage_note;
      e.detail = "crash child " + std::to_string(i);
      w->enqueue(std::move(e));
    }
    std::this_thread::sleep_for(std::chrono::microseconds(50));
  }
}
