// SPDX-License-Identifier: Apache-2.0
// Round trip of every table through Writer and Reader, history sizing, CSV, retention.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <thread>

#include "plumb/storage/codec.hpp"
#include "plumb/storage/reader.hpp"
#include "plumb/storage/schema.hpp"
#include "plumb/storage/writer.hpp"
#include "test_util.hpp"

namespace plumb::storage {
namespace {

using namespace std::chrono_literals;
using namespace test;  // tests/storage/test_util.hpp

WriterOptions fast_options(const std::filesystem::path& db) {
  return test::batched_options(db, "test-boot", 20ms);
}

// fast_options keeping 600 s of raw samples, at a wall clock 2000 s after kT0Ns, pruning 100
// rows a step only when asked.
WriterOptions pruning_options(const std::filesystem::path& db) {
  auto o = fast_options(db);
  o.retention.raw_keep_s = 600;
  o.retention.prune_rows_per_step = 100;
  o.retention.prune_interval = std::chrono::hours(1);  // only when asked
  o.now_utc_ns = [] { return kT0Ns + 2000 * kSecondNs; };
  return o;
}

TEST(StorageRoundTrip, SamplesComeBackQuantisedWithBothClocks) {
  test::ScratchDir dir;
  auto w = Writer::start(fast_options(dir.db()));
  std::atomic<std::uint64_t> acked{0};
  w->set_ack_callback([&](std::uint64_t s) { acked = s; });
  std::uint64_t last = 0;
  for (int i = 0; i < 500; ++i) {
    last = w->enqueue(make_sample("s1", i));
    w->enqueue(make_sample("s2", i, 0));
  }
  ASSERT_TRUE(w->wait_committed(last + 1, 10s));
  // The callback runs on the writer thread right after the commit that made it true.
  for (int i = 0; i < 1000 && acked.load() < last + 1; ++i) std::this_thread::sleep_for(1ms);
  EXPECT_EQ(acked.load(), last + 1);
  auto r = Reader::open(dir.db());
  ASSERT_TRUE(r) << r.error().message;
  auto got = r->samples("s1", kT0Ns, kT0Ns + 1000 * kSecondNs);
  ASSERT_TRUE(got);
  ASSERT_EQ(got->size(), 500u);
  for (int i = 0; i < 500; ++i) {
    const Sample want = make_sample("s1", i);
    const Sample& s = (*got)[static_cast<std::size_t>(i)].sample;
    EXPECT_EQ((*got)[static_cast<std::size_t>(i)].boot_id, "test-boot");
    EXPECT_EQ(s.time.utc_ns, want.time.utc_ns);
    EXPECT_EQ(s.time.mono_ns, want.time.mono_ns);
    EXPECT_NEAR(s.x_deg, want.x_deg, 0.6e-6);
    EXPECT_NEAR(s.y_deg, want.y_deg, 0.6e-6);
    ASSERT_TRUE(s.corrected);
    EXPECT_NEAR(s.corrected->xt_deg, want.corrected->xt_deg, 0.6e-6);
    EXPECT_NEAR(s.corrected->yt_deg, want.corrected->yt_deg, 0.6e-6);
    EXPECT_NEAR(s.corrected->tilt_deg, want.corrected->tilt_deg, 0.6e-6);
    EXPECT_NEAR(s.corrected->lean_azimuth_deg, 123.45, 0.006);
    EXPECT_EQ(s.corrected->calibration_id, 1);
    EXPECT_NEAR(*s.temperature_c, *want.temperature_c, 0.006);
    EXPECT_EQ(s.quality, want.quality);
  }
  auto raw_only = r->samples("s2", kT0Ns, kT0Ns + 10 * kSecondNs);
  ASSERT_TRUE(raw_only);
  ASSERT_EQ(raw_only->size(), 10u);
  EXPECT_FALSE((*raw_only)[0].sample.corrected);

  auto latest = r->latest("s1");
  ASSERT_TRUE(latest && *latest);
  EXPECT_EQ((*latest)->sample.time.utc_ns, kT0Ns + 499 * kSecondNs);
  auto none = r->latest("nope");
  ASSERT_TRUE(none);
  EXPECT_FALSE(*none);
  // A duplicate (same sensor and utc_ns) is ignored and counted.
  const auto dup = w->enqueue(make_sample("s1", 3));
  ASSERT_TRUE(w->wait_committed(dup, 5s));
  EXPECT_EQ(w->stats().duplicates, 1u);
}

TEST(StorageRoundTrip, EventsSensorsTowerValues) {
  test::ScratchDir dir;
  auto w = Writer::start(fast_options(dir.db()));
  Event e;
  e.time = {kT0Ns, 77, false};
  e.kind = EventKind::daemon_start;
  e.detail = "plumbd 0.1.0";
  w->enqueue(e);
  e.time.utc_ns += kSecondNs;
  e.kind = EventKind::sensor_state;
  e.sensor_id = "s1";
  e.detail = "ok -> faulted";
  w->enqueue(e);
  // A kind added after schema version 1 (events.kind is text: no migration).
  e.time.utc_ns += kSecondNs;
  e.kind = EventKind::access_denied;
  e.sensor_id.clear();
  e.detail = "access denied: reload refused to uid 1000";
  w->enqueue(e);
  w->enqueue(SensorInfo{"s1", R"({"driver":"sim"})", "faulted", kT0Ns});
  w->enqueue(SensorInfo{"s1", R"({"driver":"sim","rate_hz":2})", "ok", kT0Ns + 5});
  TowerValue t;
  t.tower_id = "mast";
  t.utc_ns = kT0Ns;
  t.level = 0;
  t.xt_deg = 0.01;
  t.yt_deg = -0.02;
  t.dx_t_m = 0.0087;
  t.dy_t_m = -0.001;
  t.dn_m = 0.002;
  t.de_m = 0.003;
  w->enqueue(t);
  const auto seq = w->enqueue(make_sample("s1", 0));
  ASSERT_TRUE(w->wait_committed(seq, 5s));
  auto r = Reader::open(dir.db());
  ASSERT_TRUE(r);
  auto ev = r->events(kT0Ns, kT0Ns + 10 * kSecondNs);
  ASSERT_TRUE(ev);
  ASSERT_EQ(ev->size(), 3u);
  EXPECT_EQ((*ev)[0].event.kind, EventKind::daemon_start);
  EXPECT_EQ((*ev)[0].event.time.mono_ns, 77);
  EXPECT_EQ((*ev)[1].event.sensor_id, "s1");
  EXPECT_EQ((*ev)[1].event.detail, "ok -> faulted");
  EXPECT_EQ((*ev)[2].event.kind, EventKind::access_denied);
  EXPECT_STREQ(to_string(EventKind::access_denied), "access_denied");
  EXPECT_EQ(event_kind_from_string("access_denied"), EventKind::access_denied);
  // The writer's own boot event (a boot id never seen before) is there too.
  auto all = r->events(0, std::numeric_limits<std::int64_t>::max());
  ASSERT_TRUE(all);
  EXPECT_TRUE(std::any_of(all->begin(), all->end(), [](const StoredEvent& x) {
    return x.event.kind == EventKind::boot && x.event.detail.rfind("boot ", 0) == 0;
  }));
  auto sensors = r->sensors();
  ASSERT_TRUE(sensors);
  ASSERT_EQ(sensors->size(), 1u);
  EXPECT_EQ((*sensors)[0].state, "ok");
  EXPECT_EQ((*sensors)[0].config_json, R"({"driver":"sim","rate_hz":2})");
  auto tv = r->tower_values("mast", kT0Ns, kT0Ns + 1);
  ASSERT_TRUE(tv);
  ASSERT_EQ(tv->size(), 1u);
  EXPECT_NEAR((*tv)[0].dx_t_m, 0.0087, 1e-6);
  EXPECT_NEAR((*tv)[0].yt_deg, -0.02, 1e-6);
  EXPECT_NEAR((*tv)[0].de_m, 0.003, 1e-6);
}

// A calibration row added by hand with damaged parameters (not a list entry object, a
// value of the wrong type): the reader gives the well-formed entries and does not throw.
TEST(StorageRoundTrip, ADamagedParametersRowGivesItsWellFormedEntries) {
  test::ScratchDir dir;
  auto w = Writer::start(fast_options(dir.db()));
  Calibration c;
  c.sensor_id = "s1";
  c.model = "additive";
  c.parameters = {{"k_x_deg", -0.0978, 0.0012}};
  c.provenance_json = "{}";
  c.applied_by = "alice";
  ASSERT_TRUE(w->add_calibration(c, true, "first").get());
  auto rw = Db::open(dir.db().string(), SQLITE_OPEN_READWRITE);
  ASSERT_TRUE(rw);
  ASSERT_TRUE(rw->exec(
      "INSERT INTO calibrations(sensor, model, parameters_json, provenance_json, applied_by, "
      "applied_utc_ns) SELECT id, 'additive', '[1, \"k\", {\"name\": \"k_x_deg\", \"value\": "
      "\"x\"}, {\"name\": 7}, {\"name\": \"k_y_deg\", \"value\": 0.5, \"std_error\": "
      "0.1}, {\"name\": \"k_z\"}]', '{}', 'mallory', 1 FROM sensors WHERE name = 's1'"));
  auto r = Reader::open(dir.db());
  ASSERT_TRUE(r);
  auto cals = r->calibrations("s1");
  ASSERT_TRUE(cals) << cals.error().message;
  ASSERT_EQ(cals->size(), 2u);
  const auto& params = (*cals)[1].parameters;
  ASSERT_EQ(params.size(), 2u);
  EXPECT_EQ(params[0].name, "k_y_deg");
  EXPECT_DOUBLE_EQ(params[0].value, 0.5);
  EXPECT_DOUBLE_EQ(params[0].std_error, 0.1);
  EXPECT_EQ(params[1].name, "k_z");  // no value given: 0, as the writer's defaults
  EXPECT_DOUBLE_EQ(params[1].value, 0.0);
}

TEST(StorageRoundTrip, CalibrationsAreVersionedActivatedRolledBackAndExported) {
  test::ScratchDir dir;
  auto w = Writer::start(fast_options(dir.db()));
  Calibration c;
  c.sensor_id = "s1";
  c.model = "additive";
  c.parameters = {{"k_x_deg", -0.0978, 0.0012}, {"k_y_deg", -0.2199, 0.0015}};
  c.provenance_json = R"({"sessions":[1],"observations":42})";
  c.applied_by = "alice";
  // The value futures become ready when the writer answers, so callers can wait_for() them
  // (a deferred future would report `deferred` and block in get()).
  auto f1 = w->add_calibration(c, true, "first field calibration");
  ASSERT_EQ(f1.wait_for(std::chrono::seconds(30)), std::future_status::ready);
  auto id1 = f1.get();
  ASSERT_TRUE(id1) << id1.error().message;
  c.parameters[0].value = -0.1;
  c.applied_by = "bob";
  c.provenance_json = R"({"file":"cal-2026.json"})";
  auto id2 = w->add_calibration(c, true, "re-survey").get();
  ASSERT_TRUE(id2);
  EXPECT_NE(*id1, *id2);
  auto r = Reader::open(dir.db());
  ASSERT_TRUE(r);
  EXPECT_EQ(*r->active_calibration("s1"), *id2);
  auto back = w->rollback_calibration("s1", "carol").get();
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(*back, *id1);
  EXPECT_EQ(*r->active_calibration("s1"), *id1);
  auto cals = r->calibrations("s1");
  ASSERT_TRUE(cals);
  ASSERT_EQ(cals->size(), 2u);
  EXPECT_EQ((*cals)[0].parameters[1].name, "k_y_deg");
  EXPECT_DOUBLE_EQ((*cals)[0].parameters[1].std_error, 0.0015);
  EXPECT_EQ((*cals)[1].applied_by, "bob");
  EXPECT_EQ((*cals)[1].provenance_json, R"({"file":"cal-2026.json"})");
  auto acts = r->activations("s1");
  ASSERT_TRUE(acts);
  ASSERT_EQ(acts->size(), 3u);
  EXPECT_EQ((*acts)[2].activated_by, "carol");
  // Unknown calibration ids are refused.
  EXPECT_FALSE(w->activate_calibration("s1", 999, "eve", "typo").get());
  // Calibrations are never overwritten, even by hand.
  auto rw = Db::open(dir.db().string(), SQLITE_OPEN_READWRITE);
  ASSERT_TRUE(rw);
  EXPECT_FALSE(rw->exec("UPDATE calibrations SET model='x'"));
  EXPECT_FALSE(rw->exec("DELETE FROM calibrations"));
  // The JSON copy next to the database has both calibrations and all activations.
  std::ifstream json(dir.db().string() + ".calibrations.json");
  ASSERT_TRUE(json.good());
  std::stringstream text;
  text << json.rdbuf();
  EXPECT_NE(text.str().find("\"k_x_deg\""), std::string::npos);
  EXPECT_NE(text.str().find("cal-2026.json"), std::string::npos);
  EXPECT_NE(text.str().find("\"carol\""), std::string::npos);
  auto ev = r->events(0, std::numeric_limits<std::int64_t>::max());
  ASSERT_TRUE(ev);
  EXPECT_GE(std::count_if(
                ev->begin(), ev->end(),
                [](const StoredEvent& x) { return x.event.kind == EventKind::calibration_change; }),
            5);
}

TEST(StorageRoundTrip, SessionKeepsRawReadingsOfItsWindow) {
  test::ScratchDir dir;
  auto w = Writer::start(fast_options(dir.db()));
  for (int i = 0; i < 10; ++i) w->enqueue(make_sample("s1", i));
  auto sid = w->open_session("s1", "face I/II set 1", kT0Ns + 10 * kSecondNs).get();
  ASSERT_TRUE(sid);
  for (int i = 10; i < 30; ++i) w->enqueue(make_sample("s1", i));
  w->enqueue(make_sample("s2", 15));
  ASSERT_TRUE(w->close_session(*sid, kT0Ns + 30 * kSecondNs).get());
  const auto seq = w->enqueue(make_sample("s1", 40));
  ASSERT_TRUE(w->wait_committed(seq, 5s));
  auto r = Reader::open(dir.db());
  auto sessions = r->sessions("s1");
  ASSERT_TRUE(sessions);
  ASSERT_EQ(sessions->size(), 1u);
  EXPECT_EQ((*sessions)[0].end_utc_ns, kT0Ns + 30 * kSecondNs);
  auto readings = r->session_readings(*sid);
  ASSERT_TRUE(readings);
  ASSERT_EQ(readings->size(), 20u);
  EXPECT_NEAR((*readings)[0].x_deg, make_sample("s1", 10).x_deg, 1e-6);
}

TEST(StorageRoundTrip, HistoryReturnsAboutNPointsFromTheRightSource) {
  test::ScratchDir dir;
  auto o = fast_options(dir.db());
  o.batch_max_items = 5000;
  auto w = Writer::start(o);
  const int n = 3 * 86400 / 10;  // 3 days at 0.1 Hz
  std::uint64_t seq = 0;
  for (int i = 0; i < n; ++i) seq = w->enqueue(make_sample("s1", i, 1, 10 * kSecondNs));
  ASSERT_TRUE(w->wait_committed(seq, 30s));
  auto r = Reader::open(dir.db());
  struct Case {
    std::int64_t span_ns;
    HistorySource source;
  };
  for (const Case& c :
       {Case{1800 * kSecondNs, HistorySource::raw}, Case{86400 * kSecondNs, HistorySource::minute},
        Case{3 * 86400 * kSecondNs, HistorySource::hour}}) {
    auto h = r->history("s1", kT0Ns, kT0Ns + c.span_ns, 100);
    ASSERT_TRUE(h) << h.error().message;
    EXPECT_EQ(h->source, c.source) << c.span_ns;
    EXPECT_GE(h->points.size(), 50u);
    EXPECT_LE(h->points.size(), 100u);
  }
  auto h = r->history("s1", kT0Ns, kT0Ns + 3 * 86400 * kSecondNs, 20);
  ASSERT_TRUE(h);
  EXPECT_EQ(h->source, HistorySource::hour);
  EXPECT_EQ(h->points.size(), 20u);
  std::int64_t total = 0;
  for (const auto& p : h->points) total += p.count;
  EXPECT_EQ(total, n - (n + 96) / 97);  // every sample but the bad-quality ones
}

TEST(StorageRoundTrip, CsvExportUsesConventionNames) {
  test::ScratchDir dir;
  auto w = Writer::start(fast_options(dir.db()));
  std::uint64_t seq = 0;
  for (int i = 0; i < 5; ++i) seq = w->enqueue(make_sample("s1", i));
  ASSERT_TRUE(w->wait_committed(seq, 5s));
  auto r = Reader::open(dir.db());
  std::ostringstream csv;
  ASSERT_TRUE(r->export_csv("s1", kT0Ns, kT0Ns + 100 * kSecondNs, csv));
  std::istringstream lines(csv.str());
  std::string header, first;
  std::getline(lines, header);
  std::getline(lines, first);
  EXPECT_EQ(header,
            "utc,utc_ns,mono_ns,boot_id,sensor_id,x_deg,y_deg,xt_deg,yt_deg,tilt_deg,"
            "lean_azimuth_deg,temperature_c,quality,calibration_id");
  EXPECT_EQ(first.substr(0, 25), "2025-12-06T05:46:40.000Z,");  // RFC 3339 UTC, ms
  const std::string text = csv.str();
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 6);
}

TEST(StorageRetention, PrunesOldRawInSmallStepsAndKeepsRollups) {
  test::ScratchDir dir;
  auto o = pruning_options(dir.db());
  auto w = Writer::start(o);
  std::uint64_t seq = 0;
  for (int i = 0; i < 2000; ++i) seq = w->enqueue(make_sample("s1", i));
  ASSERT_TRUE(w->wait_committed(seq, 10s));
  ASSERT_TRUE(w->prune_now().get());
  auto r = Reader::open(dir.db());
  auto left = r->samples("s1", 0, std::numeric_limits<std::int64_t>::max());
  EXPECT_EQ(left->size(), 1900u);  // one step removes 100 rows
  for (int i = 0; i < 20; ++i) ASSERT_TRUE(w->prune_now().get());
  left = r->samples("s1", 0, std::numeric_limits<std::int64_t>::max());
  ASSERT_EQ(left->size(), 600u);
  EXPECT_EQ(left->front().sample.time.utc_ns, kT0Ns + 1400 * kSecondNs);
  auto minutes = r->rollups("s1", 60, kT0Ns - 3600 * kSecondNs, kT0Ns + 2000 * kSecondNs);
  EXPECT_EQ(minutes->size(), 34u);  // rollups outlive raw samples
  EXPECT_EQ(w->stats().pruned_rows, 1400u);
}

// A silent sensor with fewer due rows than a step's limit (docs/storage.md §3 "Retention":
// each step reads only the oldest prune_rows_per_step x sensors rows): it loses them in the
// first step, the busy one keeps to the per-step limit, and exactly the due rows go.
TEST(StorageRetention, SilentSensorWithFewDueRowsGoesInTheFirstStep) {
  test::ScratchDir dir;
  auto o = pruning_options(dir.db());
  auto w = Writer::start(o);
  std::uint64_t seq = 0;
  for (int i = 0; i < 2000; ++i) {
    seq = w->enqueue(make_sample("busy", i));
    if (i < 5) seq = w->enqueue(make_sample("quiet", i));
  }
  ASSERT_TRUE(w->wait_committed(seq, 10s));
  ASSERT_TRUE(w->prune_now().get());
  auto r = Reader::open(dir.db());
  const auto all = std::numeric_limits<std::int64_t>::max();
  EXPECT_TRUE(r->samples("quiet", 0, all)->empty());
  EXPECT_EQ(r->samples("busy", 0, all)->size(), 1900u);
  EXPECT_EQ(w->stats().pruned_rows, 105u);
  for (int i = 0; i < 20; ++i) ASSERT_TRUE(w->prune_now().get());
  auto left = r->samples("busy", 0, all);
  ASSERT_EQ(left->size(), 600u);
  EXPECT_EQ(left->front().sample.time.utc_ns, kT0Ns + 1400 * kSecondNs);
  EXPECT_EQ(w->stats().pruned_rows, 1405u);
}

TEST(StorageRetention, SizeBoundRemovesOldestRawFirst) {
  test::ScratchDir dir;
  auto o = fast_options(dir.db());
  o.retention.raw_keep_s = 0;
  o.retention.max_db_bytes = 160 * 1024;
  o.retention.prune_rows_per_step = 500;
  o.retention.prune_interval = std::chrono::hours(1);
  auto w = Writer::start(o);
  std::uint64_t seq = 0;
  for (int i = 0; i < 5000; ++i) seq = w->enqueue(make_sample("s1", i));
  ASSERT_TRUE(w->wait_committed(seq, 10s));
  for (int i = 0; i < 20; ++i) ASSERT_TRUE(w->prune_now().get());
  auto r = Reader::open(dir.db());
  auto left = r->samples("s1", 0, std::numeric_limits<std::int64_t>::max());
  ASSERT_FALSE(left->empty());
  EXPECT_LT(left->size(), 5000u);
  EXPECT_EQ(left->back().sample.time.utc_ns, kT0Ns + 4999 * kSecondNs);  // newest kept
  const auto used =
      *r->db().query_int("PRAGMA page_count") - *r->db().query_int("PRAGMA freelist_count");
  EXPECT_LE(used * 4096, 160 * 1024);
}

}  // namespace
}  // namespace plumb::storage
