// SPDX-License-Identifier: Apache-2.0
// Topics and payloads (docs/uplink.md "Topics", "Payloads"): names, units, keys, rounding,
// rollup statistics, the alarm contract. Writes one example of every payload to
// uplink_payload_examples.txt for uplink.payload_schema (docs/uplink.schema.json).
#include "plumb/uplink/payload.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

namespace {

using nlohmann::json;
using namespace plumb;

storage::KeyedSample sample(const std::string& sensor, std::int64_t utc_ns, double x, double y,
                            bool corrected, std::uint32_t quality = 0) {
  storage::KeyedSample k;
  k.key = {utc_ns, sensor == "a" ? 1 : 2};
  auto& s = k.stored.sample;
  s.sensor_id = sensor;
  s.time.utc_ns = utc_ns;
  s.x_deg = x;
  s.y_deg = y;
  s.quality = quality;
  s.temperature_c = 21.25;
  if (corrected) {
    storage::CorrectedTilt c;
    c.xt_deg = x + 0.1;
    c.yt_deg = y - 0.1;
    c.tilt_deg = 0.2;
    c.lean_azimuth_deg = 135.5;
    c.calibration_id = 3;
    s.corrected = c;
  }
  return k;
}

constexpr std::int64_t kMin = 60'000'000'000;
constexpr std::int64_t kT0 = 1'766'500'000LL * 1'000'000'000 / kMin * kMin;

TEST(UplinkTopics, VersionedNamesAndSafeLevels) {
  uplink::Topics t("plumb/v1", "tower/7+#");
  EXPECT_EQ(t.status(), "plumb/v1/tower_7__/status");
  EXPECT_EQ(t.samples("L1-x"), "plumb/v1/tower_7__/L1-x/samples");
  EXPECT_EQ(t.tower(), "plumb/v1/tower_7__/tower");
  EXPECT_EQ(t.alarm("tilt/L2"), "plumb/v1/tower_7__/alarm/tilt_L2");
  EXPECT_EQ(t.event(), "plumb/v1/tower_7__/event");
  EXPECT_EQ(uplink::topic_level(""), "_");
}

TEST(UplinkPayload, SamplesCarryTheirKeyUnitsAndStorageResolution) {
  const auto a = sample("a", kT0 + 123, 0.0501230000000001, -0.03, true);
  const auto b = sample("a", kT0 + 456, std::nan(""), 0.0, false, 4);
  const std::string text = uplink::samples_payload("t1", "a", {&a.stored, &b.stored});
  EXPECT_NE(text.find("\"x_deg\":0.050123,"), std::string::npos) << text;
  const json j = json::parse(text);
  EXPECT_EQ(j["tower"], "t1");
  EXPECT_EQ(j["sensor"], "a");
  ASSERT_EQ(j["samples"].size(), 2u);
  EXPECT_EQ(j["samples"][0]["utc_ns"], kT0 + 123);
  EXPECT_EQ(j["samples"][0]["xt_deg"], 0.150123);
  EXPECT_EQ(j["samples"][0]["calibration_id"], 3);
  EXPECT_EQ(j["samples"][0]["temperature_c"], 21.25);
  EXPECT_FALSE(j["samples"][1].contains("x_deg")) << "non-finite values are left out";
  EXPECT_FALSE(j["samples"][1].contains("xt_deg"));
  EXPECT_EQ(j["samples"][1]["quality"], 4);
}

TEST(UplinkPayload, MinuteRollupsEqualANaiveComputationAndSkipBadSamples) {
  std::vector<storage::KeyedSample> rows;
  double sx = 0, sxx = 0;
  for (int i = 0; i < 60; ++i) {
    const double x = 0.01 * i;
    rows.push_back(sample("a", kT0 + i * 1'000'000'000LL, x, 0.5, true));
    sx += x;
    sxx += x * x;
    rows.push_back(sample("b", kT0 + i * 1'000'000'000LL + 1, 1.0, 2.0, false));
  }
  rows.push_back(sample("a", kT0 + 30'500'000'000LL, 99.0, 99.0, true, 1u << 0 /* out of range */));
  rows.push_back(sample("a", kT0 + kMin, 0.3, 0.3, true));  // the next minute
  const auto r = uplink::minute_rollups(rows);
  ASSERT_EQ(r.size(), 3u);
  EXPECT_EQ(r[0].sensor_id, "a");
  EXPECT_EQ(r[0].start_utc_ns, kT0);
  EXPECT_EQ(r[0].n, 60);
  const double mean = sx / 60, var = (sxx - 60 * mean * mean) / 59;
  EXPECT_NEAR(r[0].x_mean_deg, mean, 1e-12);
  EXPECT_NEAR(r[0].x_std_deg, std::sqrt(var), 1e-12);
  EXPECT_NEAR(r[0].xt_mean_deg, mean + 0.1, 1e-12);
  EXPECT_EQ(r[1].start_utc_ns, kT0 + kMin);
  EXPECT_EQ(r[1].n, 1);
  EXPECT_EQ(r[1].x_std_deg, 0.0);
  EXPECT_EQ(r[2].sensor_id, "b");
  EXPECT_EQ(r[2].nc, 0);
  const json ja = json::parse(uplink::rollups_payload("t1", "a", {&r[0]}, false));
  EXPECT_EQ(ja["period_s"], 60);
  EXPECT_EQ(ja["rollups"][0]["n"], 60);
  EXPECT_TRUE(ja["rollups"][0].contains("xt_deg"));
  EXPECT_FALSE(ja["rollups"][0].contains("x_deg"));
  EXPECT_FALSE(ja["rollups"][0].contains("xt_std_deg")) << "deviations only with rollup_std";
  const json js = json::parse(uplink::rollups_payload("t1", "a", {&r[0]}, true));
  EXPECT_EQ(js["rollups"][0]["xt_std_deg"], uplink::round6(r[0].xt_std_deg));
  const json jb = json::parse(uplink::rollups_payload("t1", "b", {&r[2]}, false));
  EXPECT_EQ(jb["rollups"][0]["x_deg"], 1.0) << "uncalibrated: the raw axes";
}

TEST(UplinkPayload, AlarmDetailIsPublishedOnlyWhenItIsAJsonObjectWithAnId) {
  storage::KeyedEvent e;
  e.id = 42;
  e.kind = "alarm_raised";
  e.event.time.utc_ns = kT0;
  e.event.detail = R"({"id":"tilt-L2","kind":"tilt","state":"raised","previous_state":"clear",)"
                   R"("value":0.31,"limit":0.3,"unit":"deg"})";
  ASSERT_TRUE(uplink::is_alarm_kind(e.kind));
  const auto m = uplink::alarm_message("t1", e);
  ASSERT_TRUE(m);
  EXPECT_EQ(m->id, "tilt-L2");
  const json j = json::parse(m->payload);
  EXPECT_EQ(j["state"], "raised");
  EXPECT_EQ(j["event_kind"], "alarm_raised");
  EXPECT_EQ(j["event_id"], 42);
  EXPECT_EQ(j["utc_ns"], kT0);
  e.event.detail = "tilt above limit";  // not JSON
  EXPECT_FALSE(uplink::alarm_message("t1", e));
  e.event.detail = R"({"kind":"tilt"})";  // no id
  EXPECT_FALSE(uplink::alarm_message("t1", e));
  EXPECT_FALSE(uplink::is_alarm_kind("gap"));
}

// Every payload kind once, for the JSON Schema check (uplink.payload_schema in CMake).
TEST(UplinkPayload, ExamplesForTheSchemaCheck) {
  std::ofstream out("uplink_payload_examples.txt");
  const auto a = sample("a", kT0 + 5, 0.05, -0.03, true);
  const auto b = sample("b", kT0 + 6, 0.05, -0.03, false);
  out << "plumb/v1/t1/a/samples\t" << uplink::samples_payload("t1", "a", {&a.stored}) << "\n";
  out << "plumb/v1/t1/b/samples\t" << uplink::samples_payload("t1", "b", {&b.stored}) << "\n";
  const auto r = uplink::minute_rollups({a, b});
  out << "plumb/v1/t1/a/samples\t" << uplink::rollups_payload("t1", "a", {&r[0]}, false) << "\n";
  out << "plumb/v1/t1/a/samples\t" << uplink::rollups_payload("t1", "a", {&r[0]}, true) << "\n";
  out << "plumb/v1/t1/b/samples\t" << uplink::rollups_payload("t1", "b", {&r[1]}, true) << "\n";
  storage::TowerValue l1{"t1", kT0, 1, 0.01, -0.02, 0.001, 0.002, 0.003, 0.004};
  storage::TowerValue top{"t1", kT0, 0, 0, 0, 0.01, 0.02, 0.03, 0.04};
  out << "plumb/v1/t1/tower\t" << uplink::tower_payload("t1", "fixed", {l1, top}) << "\n";
  storage::KeyedEvent e;
  e.id = 7;
  e.kind = "gap";
  e.event.time.utc_ns = kT0;
  e.event.detail = R"({"uplink":"default","stream":"samples","after_utc_ns":1,"before_utc_ns":2})";
  storage::KeyedEvent al = e;
  al.id = 8;
  al.kind = "alarm_raised";
  al.event.sensor_id = "a";
  al.event.detail = R"({"id":"tilt-L2","kind":"tilt","state":"raised","previous_state":"clear",)"
                    R"("value":0.31,"limit":0.3,"unit":"deg"})";
  out << "plumb/v1/t1/event\t" << uplink::events_payload("t1", {&e, &al}) << "\n";
  out << "plumb/v1/t1/alarm/tilt-L2\t" << uplink::alarm_message("t1", al)->payload << "\n";
  out << "plumb/v1/t1/status\t" << uplink::status_payload("t1", "online", "", kT0, "0.1.0") << "\n";
  out << "plumb/v1/t1/status\t"
      << uplink::status_payload("t1", "offline", "connection lost", std::nullopt, "") << "\n";
  EXPECT_TRUE(out.good());
}

}  // namespace
