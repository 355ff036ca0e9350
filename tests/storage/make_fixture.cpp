// SPDX-License-Identifier: Apache-2.0
// Writes the schema-v1 fixture database (tests/storage/fixtures/v1.db) through the Writer.
//
// Run once per schema version, before the schema changes: plumb_storage_make_fixture OUT.db.
// The committed file is what forward migrations are tested against; never regenerate an
// old version's fixture with newer code.
#include <spdlog/spdlog.h>

#include <cmath>
#include <filesystem>

#include "plumb/storage/schema.hpp"
#include "plumb/storage/writer.hpp"

int main(int argc, char** argv) {
  using namespace plumb::storage;
  if (argc != 2) {
    spdlog::error("usage: plumb_storage_make_fixture OUT.db");
    return 2;
  }
  std::filesystem::remove(argv[1]);
  constexpr std::int64_t kT0 = 1'765'000'000'000'000'000;
  WriterOptions o;
  o.db_path = argv[1];
  o.boot_id = "fixture-boot";
  o.export_calibrations_json = false;
  o.retention.raw_keep_s = 0;  // fixture data is dated 2025
  o.retention.minute_keep_s = 0;
  auto w = Writer::start(o);
  Calibration c;
  c.sensor_id = "tower-a/level-1";
  c.model = "additive";
  c.parameters = {{"k_x_deg", -0.0978, 0.0012}, {"k_y_deg", 0.2199, 0.0015}};
  c.provenance_json = R"({"file":"fixture"})";
  c.applied_by = "fixture";
  c.applied_utc_ns = kT0;
  const auto cal = w->add_calibration(c, true, "fixture").get();
  if (!cal) return 1;
  auto session = w->open_session("tower-a/level-1", "fixture session", kT0 + 60'000'000'000).get();
  if (!session) return 1;
  std::uint64_t seq = 0;
  for (int i = 0; i < 180; ++i) {
    for (const char* name : {"tower-a/level-1", "tower-a/level-2"}) {
      Sample s;
      s.sensor_id = name;
      s.time = {kT0 + i * 1'000'000'000LL, 1'000'000'000LL + i * 1'000'000'000LL, false};
      s.x_deg = 0.1 + 0.001 * i;
      s.y_deg = -0.2 + 0.0005 * i;
      if (name[14] == '1')
        s.corrected = CorrectedTilt{s.x_deg - 0.0978, s.y_deg + 0.2199, 0.05, 33.0, *cal};
      s.temperature_c = 12.25;
      s.quality = i % 60 == 59 ? 4u : 0u;
      seq = w->enqueue(s);
    }
  }
  if (!w->close_session(*session, kT0 + 120'000'000'000).get()) return 1;
  w->enqueue(TowerValue{"tower-a", kT0, 0, 0.01, 0.02, 0.003, 0.004, 0.005, 0.006});
  w->enqueue(SensorInfo{"tower-a/level-1", R"({"driver":"sim"})", "ok", kT0});
  Event e;
  e.time = {kT0, 1, false};
  e.kind = EventKind::daemon_start;
  e.detail = "fixture";
  w->enqueue(e);
  const auto last = w->enqueue(
      Sample{"tower-a/level-2", {kT0 + 500'000'000'000LL, 1, false}, 0.3, 0.4, {}, {}, 0});
  if (!w->wait_committed(last, std::chrono::seconds(10))) return 1;
  (void)seq;
  w.reset();  // the last connection to close checkpoints and removes the -wal file
  spdlog::info("wrote {} (schema version {})", argv[1], kSchemaVersion);
  return 0;
}
