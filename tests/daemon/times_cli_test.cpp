// SPDX-License-Identifier: Apache-2.0
// Issue 13 "Times" and "Output and export" end to end: the real plumbd polling plumbsim,
// behind the real plumbctl. Tables in UTC with a Z (whatever TZ says) or --local with the
// offset; every printed time accepted back; history CSV with sensor and calibration;
// buckets from the first sample; export paging through every sample; watch marking stale
// readings (docs/conventions.md §8, docs/protocol.md "Export").
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "daemon_fixture.hpp"
#include "plumb/storage/reader.hpp"
#include "plumb/time.hpp"
#include "plumb/time_text.hpp"
#include "wait.hpp"

namespace {

using json = nlohmann::json;
using plumb::testing::Daemon;
using plumb::testing::one_bus_scenario_json;
using namespace std::chrono_literals;

struct Ctl {
  int code = -1;
  std::string out, err;
};

// plumbctl ARGS --socket S, with `env` ("TZ=..."), through the shell.
Ctl plumbctl(const Daemon& d, const std::string& args, const std::string& env = "") {
  const std::string out = d.dir() / "ctl.out", err = d.dir() / "ctl.err";
  const std::string cmd = env + " '" + std::string(PLUMBCTL_PATH) + "' " + args + " --socket '" +
                          d.socket() + "' > '" + out + "' 2> '" + err + "'";
  const int st = std::system(cmd.c_str());
  return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, plumb::testing::read_file(out),
          plumb::testing::read_file(err)};
}

json ctl_json(const Daemon& d, const std::string& args) {
  const Ctl c = plumbctl(d, args + " --json");
  EXPECT_EQ(c.code, 0) << args << ": " << c.err;
  json j = json::parse(c.out, nullptr, false);
  EXPECT_FALSE(j.is_discarded()) << c.out;
  return j;
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  std::istringstream in(line);
  while (std::getline(in, cell, ',')) out.push_back(cell);
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

using plumb::testing::eventually;

class TimesCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    daemon_ = new Daemon("");
    ASSERT_TRUE(daemon_->ready()) << daemon_->log();
    // A few committed samples (durability window 1 s) for history and export.
    ASSERT_TRUE(eventually([] {
      auto r = plumb::storage::Reader::open(db());
      if (!r) return false;
      auto s = r->samples("jy", 0, plumb::utc_ns());
      return s && s->size() >= 20;
    }));
  }
  static void TearDownTestSuite() {
    delete daemon_;
    daemon_ = nullptr;
  }
  static std::string db() { return daemon_->dir() / "state/plumb.db"; }
  static const Daemon& d() { return *daemon_; }
  static inline Daemon* daemon_ = nullptr;
};

// `latest` in New York: the table's time is UTC with a Z, the same instant as the JSON's.
TEST_F(TimesCli, TablesPrintUtcWithZWhateverTz) {
  const Ctl t = plumbctl(d(), "latest jy", "TZ=America/New_York");
  ASSERT_EQ(t.code, 0) << t.err;
  const auto rows = lines_of(t.out);
  ASSERT_EQ(rows.size(), 2u) << t.out;
  std::smatch m;
  const std::regex cell(R"(jy\s+(\d{4}-\d\d-\d\d \d\d:\d\d:\d\dZ) )");
  ASSERT_TRUE(std::regex_search(rows[1], m, cell)) << rows[1];
  auto back = plumb::parse_time(m[1].str(), 0);
  ASSERT_TRUE(back) << back.error().message;
  const auto j = ctl_json(d(), "latest jy");
  const std::int64_t utc_ns = j["samples"][0]["utc_ns"];
  // The table was printed first: its sample is the same or an earlier one.
  EXPECT_LE(*back, utc_ns);
  EXPECT_GT(*back, utc_ns - 60 * plumb::kNsPerS);
  // Machine output: RFC 3339 UTC with milliseconds.
  EXPECT_TRUE(std::regex_match(j["samples"][0]["utc"].get<std::string>(),
                               std::regex(R"(\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\.\d{3}Z)")))
      << j["samples"][0]["utc"];
}

// --local: the local time with its offset (New York in December: -05:00; Kolkata +05:30).
TEST_F(TimesCli, LocalPrintsTheOffset) {
  for (const auto& [tz, offset] : {std::pair{"America/New_York", std::string("-0[45]:00")},
                                   std::pair{"Asia/Kolkata", std::string(R"(\+05:30)")}}) {
    const Ctl t = plumbctl(d(), "latest jy --local", std::string("TZ=") + tz);
    ASSERT_EQ(t.code, 0) << t.err;
    const auto rows = lines_of(t.out);
    ASSERT_EQ(rows.size(), 2u) << t.out;
    EXPECT_TRUE(std::regex_search(rows[1], std::regex(R"(\d\d:\d\d:\d\d)" + offset + " ")))
        << tz << ": " << rows[1];
    // The header's time column is as wide as the cells (25 characters with an offset): the
    // right-aligned x_deg heading ends where the x_deg values end.
    const std::size_t x_end = 14 + 1 + 25 + 1 + 9;
    EXPECT_EQ(rows[0].find("x_deg") + 5, x_end) << rows[0];
    EXPECT_EQ(rows[1][x_end - 10], ' ') << rows[1];
    EXPECT_NE(rows[1].substr(x_end - 9, 9).find('.'), std::string::npos) << rows[1];
  }
}

// Every form a time is printed in, and the relative ones, is accepted by --from.
TEST_F(TimesCli, EveryPrintedFormIsAcceptedAsInput) {
  const std::int64_t t = plumb::utc_ns() - 120 * plumb::kNsPerS;
  const std::string table = plumb::format_table_utc(t);           // 2026-12-17 21:40:00Z
  const std::string rfc = plumb::format_rfc3339_utc_ms(t);        // ...T21:40:00.123Z
  const std::string no_zone = table.substr(0, table.size() - 1);  // UTC without --local
  const std::string minutes = table.substr(0, 16);                // 2026-12-17 21:40
  for (const std::string& from : {table, rfc, no_zone, minutes, std::string("-5m"),
                                  std::string("now-300s"), std::string("-1h30m")}) {
    const Ctl c = plumbctl(d(), "history jy --from '" + from + "' --points 10");
    EXPECT_EQ(c.code, 0) << from << ": " << c.err;
  }
  // --local: what --local printed, and a zone-less time read as local.
  const Ctl local =
      plumbctl(d(), "history jy --local --from '" + minutes + "' --points 10", "TZ=Asia/Kolkata");
  EXPECT_EQ(local.code, 0) << local.err;
  const Ctl bad = plumbctl(d(), "history jy --from '2026-02-30 10:00'");
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("'2026-02-30 10:00'"), std::string::npos) << bad.err;
  EXPECT_NE(bad.err.find("no day 30"), std::string::npos) << bad.err;
}

// history --csv: sensor and calibration of each point; the first bucket starts at the first
// sample, not before the daemon started.
TEST_F(TimesCli, HistoryCsvHasSensorAndCalibrationAndStartsAtTheFirstSample) {
  const Ctl c = plumbctl(d(), "history jy --from -5m --points 5 --csv");
  ASSERT_EQ(c.code, 0) << c.err;
  const auto rows = lines_of(c.out);
  ASSERT_GE(rows.size(), 2u) << c.out;
  EXPECT_EQ(rows[0].rfind("utc,utc_ns,sensor,calibration_id,count,xt_deg", 0), 0u) << rows[0];
  const auto first = split(rows[1]);
  ASSERT_GE(first.size(), 5u);
  EXPECT_EQ(first[2], "jy");
  EXPECT_EQ(first[3], "0");  // no calibration applied: one calibration, id 0

  const auto st = ctl_json(d(), "status");
  const std::int64_t started = st["daemon"]["started_utc_ns"];
  const auto h = ctl_json(d(), "history jy --from -5m --points 5");
  ASSERT_FALSE(h["points"].empty());
  EXPECT_GE(h["points"][0]["utc_ns"].get<std::int64_t>(), started);
  EXPECT_EQ(h["points"][0]["utc_ns"], h["first_utc_ns"]);
  auto r = plumb::storage::Reader::open(db());
  ASSERT_TRUE(r);
  auto s = r->samples("jy", 0, plumb::utc_ns(), 1);
  ASSERT_TRUE(s && !s->empty());
  EXPECT_EQ(h["first_utc_ns"].get<std::int64_t>(), s->front().sample.time.utc_ns);
  EXPECT_EQ(h["points"][0]["calibration_id"], 0);
}

TEST_F(TimesCli, LatestEventsAndCalibHistoryHaveCsv) {
  const Ctl la = plumbctl(d(), "latest --csv");
  ASSERT_EQ(la.code, 0) << la.err;
  EXPECT_EQ(lines_of(la.out)[0].rfind("utc,utc_ns,mono_ns,boot_id,sensor_id,x_deg", 0), 0u);
  EXPECT_EQ(split(lines_of(la.out).at(1)).at(4), "jy");
  const Ctl ev = plumbctl(d(), "events --csv");
  ASSERT_EQ(ev.code, 0) << ev.err;
  EXPECT_EQ(lines_of(ev.out)[0], "utc,utc_ns,id,kind,sensor,detail,stored");
  EXPECT_NE(ev.out.find(",daemon_start,"), std::string::npos) << ev.out;
  const Ctl ch = plumbctl(d(), "calib history jy --csv");
  ASSERT_EQ(ch.code, 0) << ch.err;
  EXPECT_EQ(lines_of(ch.out)[0],
            "record,sensor,calibration_id,utc,utc_ns,by,model,parameters,reason");
  EXPECT_EQ(plumbctl(d(), "latest --csv --json").code, 2);  // one output format
}

// export pages through every stored sample of the span (here 7 per request: many pages),
// oldest first, none twice, none left out: the same rows the database holds.
TEST_F(TimesCli, ExportStreamsEverySampleInPages) {
  // A span whose samples are all committed (window 1 s) and more than three pages long.
  std::int64_t to = 0;
  ASSERT_TRUE(eventually([&] {
    to = plumb::utc_ns() - 3 * plumb::kNsPerS;
    auto r = plumb::storage::Reader::open(db());
    if (!r) return false;
    auto s = r->samples("jy", 0, to);
    return s && s->size() >= 22;
  }));
  const std::string to_text = plumb::format_rfc3339_utc_ms(to);
  const Ctl c = plumbctl(d(), "export jy --from -1h --to '" + to_text + "' --page 7 --csv");
  ASSERT_EQ(c.code, 0) << c.err;
  const auto rows = lines_of(c.out);
  ASSERT_GE(rows.size(), 21u);
  EXPECT_EQ(rows[0].rfind("utc,utc_ns,mono_ns,boot_id,sensor_id", 0), 0u);
  std::int64_t last = 0;
  for (std::size_t i = 1; i < rows.size(); ++i) {
    const auto f = split(rows[i]);
    ASSERT_EQ(f.size(), 14u) << rows[i];
    const std::int64_t t = std::stoll(f[1]);
    EXPECT_GT(t, last) << "row " << i;
    last = t;
    EXPECT_EQ(f[0], plumb::format_rfc3339_utc_ms(t));
    EXPECT_EQ(f[4], "jy");
    EXPECT_FALSE(f[3].empty());  // boot id
  }
  auto r = plumb::storage::Reader::open(db());
  ASSERT_TRUE(r);
  auto s = r->samples("jy", plumb::utc_ns() - 3600 * plumb::kNsPerS - 60 * plumb::kNsPerS, to);
  ASSERT_TRUE(s);
  EXPECT_EQ(rows.size() - 1, s->size());
  const Ctl jl = plumbctl(d(), "export jy --from -1h --to '" + to_text + "' --page 5000 --jsonl");
  ASSERT_EQ(jl.code, 0) << jl.err;
  EXPECT_EQ(lines_of(jl.out).size(), rows.size() - 1);
  EXPECT_EQ(plumbctl(d(), "export jy --from now --to -1h").code, 2);
  EXPECT_EQ(plumbctl(d(), "export nosuch --csv").code, 2);
}

// watch: a sensor that stopped answering still has its latest reading; it comes first,
// marked stale with its age, and --count counts only fresh ones.
TEST(TimesWatch, StaleReadingsAreMarkedAndNotCounted) {
  const std::string scenario = one_bus_scenario_json(12, R"(
      {"id": "jy", "preset": "jingyan-tll90s", "address": 1,
       "tilt": {"x_deg": 0.05, "y_deg": -0.03}, "noise_deg": 0.001},
      {"id": "quiet", "preset": "jingyan-tll90s", "address": 2,
       "tilt": {"x_deg": 0.01, "y_deg": 0.02}, "noise_deg": 0.001,
       "faults": [{"kind": "no_reply", "start_s": 6, "duration_s": 100000}]})");
  // A second sensor after the [socket] table (TOML allows array entries anywhere).
  const Daemon d(R"(
[[sensor]]
id = "quiet"
bus = "bus0"
level = "L1"
driver = "jingyan-tll90s"
address = 2
poll_interval_ms = 200
)",
                 {}, scenario);
  ASSERT_TRUE(d.ready()) << d.log();
  std::int64_t quiet_utc_ns = 0;
  ASSERT_TRUE(eventually([&] {
    const auto s = ctl_json(d, "sensors");
    for (const auto& x : s["sensors"]) {
      if (x["id"] == "quiet" && x["readings"].get<int>() > 0 && x["state"] != "ok" &&
          x["latest_utc_ns"].is_number()) {
        quiet_utc_ns = x["latest_utc_ns"];
        return true;
      }
    }
    return false;
  })) << d.log();
  // Some time after quiet's last reading, so that its age is plain.
  ASSERT_TRUE(eventually([&] { return plumb::utc_ns() - quiet_utc_ns > 1 * plumb::kNsPerS; }));
  const Ctl w = plumbctl(d, "watch --count 3 --json");
  ASSERT_EQ(w.code, 0) << w.err;
  int fresh = 0;
  bool quiet_stale = false;
  for (const auto& l : lines_of(w.out)) {
    const auto j = json::parse(l);
    if (j.value("stale", false)) {
      EXPECT_GT(j["age_s"].get<double>(), 0.0);
      if (j["sensor"] == "quiet") {
        quiet_stale = true;
        EXPECT_GT(j["age_s"].get<double>(), 1.0);
      }
    } else {
      ++fresh;
      EXPECT_EQ(j["sensor"], "jy");
    }
  }
  EXPECT_TRUE(quiet_stale) << w.out;
  EXPECT_EQ(fresh, 3) << w.out;
  const Ctl unknown = plumbctl(d, "watch --count 1 --sensor quiet-or-jy");
  EXPECT_EQ(unknown.code, 2);
}

}  // namespace
