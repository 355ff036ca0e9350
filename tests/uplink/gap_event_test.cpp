// SPDX-License-Identifier: Apache-2.0
// Issue 14: data pruned before it could be sent becomes a `gap` event, also published
// (docs/uplink.md "Gaps"). The real plumbd and the real mosquitto: with the broker away, the
// database holds an hour of history stamped 500 days ago (the default raw retention is 400
// days) of which the stored cursor says the first 10 minutes were sent. plumbd's retention
// prunes that history before the broker is back; once it is, the uplink stores one gap event
// naming the cursor and the oldest row left, publishes it on .../event, sends nothing of the
// pruned history, and everything stored since.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <set>
#include <string>

#include "broker_fixture.hpp"
#include "bulk_history.hpp"
#include "daemon_fixture.hpp"
#include "plumb/time.hpp"
#include "uplink_test_util.hpp"

namespace {

using namespace plumb::testing;
using namespace std::chrono_literals;
using nlohmann::json;
using namespace plumb::testing::uplink;  // uplink_test_util.hpp

constexpr std::int64_t kSecondNs = 1'000'000'000;
constexpr std::int64_t kHistoryRows = 3600;  // 1 Hz

// One value of the database (sqlite3 CLI), "" when none.
std::string query(const Daemon& d, const std::string& sql) {
  const std::string out = d.dir() / "query.txt";
  std::system(("sqlite3 -cmd '.timeout 5000' '" + d.dir() / "state/plumb.db" + "' \"" + sql +
               "\" > '" + out + "'")
                  .c_str());
  std::string v = read_file(out);
  while (!v.empty() && (v.back() == '\n' || v.back() == '\r')) v.pop_back();
  return v;
}

// The gap events published on .../event, their details.
std::vector<json> published_gaps(const Broker& b) {
  std::vector<json> out;
  for (const auto& [topic, j] : b.received()) {
    if (topic != "plumb/v1/limits/event" || !j.contains("events")) continue;
    for (const auto& e : j["events"]) {
      if (e["kind"] != "gap") continue;
      const auto& detail = e["detail"];
      out.push_back(detail.is_string() ? json::parse(detail.get<std::string>(), nullptr, false)
                                       : detail);
    }
  }
  return out;
}

using UplinkGap = BrokerTest;

TEST_F(UplinkGap, SamplesPrunedBeforeTheyWereSentAreAPublishedGapEvent) {
  broker_.stop();  // the fixture's subscriber keeps its session: what is published is queued
  Daemon d(uplink_section(broker_));
  ASSERT_TRUE(d.ready()) << d.log();
  ASSERT_TRUE(wait_until([&] { return stored_samples(d).size() >= 5; }, 20s)) << d.log();
  ASSERT_EQ(d.stop(), 0);
  const std::string db = d.dir() / "state/plumb.db";
  const std::int64_t history_start = plumb::utc_ns() - 500LL * 86'400 * kSecondNs;
  ASSERT_EQ(load_history(db, "jy", history_start, kHistoryRows), "");
  const std::int64_t cursor_utc_ns = history_start + 600 * kSecondNs;
  ASSERT_EQ(query(d, fmt::format("INSERT INTO uplink_cursors(uplink, stream, key_utc_ns, key_sub, "
                                 "updated_utc_ns) SELECT 'default', 'samples', {}, id, {} FROM "
                                 "sensors WHERE name = 'jy'; SELECT changes();",
                                 cursor_utc_ns, cursor_utc_ns)),
            "1");
  ASSERT_TRUE(d.start()) << d.log();
  // Retention (every 2 s, the oldest rows first) prunes the whole history.
  const std::int64_t history_end = history_start + kHistoryRows * kSecondNs;
  ASSERT_TRUE(wait_until(
      [&] {
        const auto s = stored_samples(d);
        return !s.empty() && s.front() >= history_end;
      },
      60s))
      << d.log();
  EXPECT_EQ(query(d, "SELECT COUNT(*) FROM events WHERE kind = 'gap'"), "0")
      << "a gap before the uplink could look";
  ASSERT_TRUE(broker_.start());
  ASSERT_TRUE(wait_until([&] { return !published_gaps(broker_).empty(); }, 30s))
      << status(d).dump() << d.log();
  const auto gaps = published_gaps(broker_);
  ASSERT_EQ(gaps.size(), 1u);
  const json& g = gaps.front();
  EXPECT_EQ(g["uplink"], "default") << g.dump();
  EXPECT_EQ(g["stream"], "samples") << g.dump();
  EXPECT_EQ(g["after_utc_ns"].get<std::int64_t>(), cursor_utc_ns) << g.dump();
  const auto stored = stored_samples(d);
  ASSERT_FALSE(stored.empty());
  EXPECT_EQ(g["before_utc_ns"].get<std::int64_t>(), stored.front()) << g.dump();
  EXPECT_EQ(query(d, "SELECT COUNT(*) FROM events WHERE kind = 'gap'"), "1");
  // Everything stored (up to 2 s before the newest) arrives, and nothing of the history.
  std::size_t missing = 0, history_sent = 0;
  EXPECT_TRUE(wait_until(
      [&] {
        const auto now_stored = stored_samples(d);
        const auto got = received_samples(broker_);
        std::set<std::int64_t> u;
        if (!got.empty()) u.insert(got.begin()->second.begin(), got.begin()->second.end());
        missing = history_sent = 0;
        for (auto t : u) history_sent += t < history_end;
        for (auto t : now_stored) missing += t < now_stored.back() - 2 * kSecondNs && !u.count(t);
        return missing == 0;
      },
      20s))
      << missing << " stored samples never arrived";
  EXPECT_EQ(history_sent, 0u);
  ASSERT_EQ(d.stop(), 0);
  EXPECT_EQ(query(d, "SELECT COUNT(*) FROM events WHERE kind = 'gap'"), "1") << "one gap, once";
}

}  // namespace
