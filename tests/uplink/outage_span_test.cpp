// SPDX-License-Identifier: Apache-2.0
// Issue 14's outage, at the spans (docs/uplink.md "Tests"): the real plumbd publishes
// to the real mosquitto (TLS from a CA made by the fixture, a password file) for 20 s, the
// broker is stopped for 30 s, then started again. Both spans are held by a deadline on the
// steady clock, and the test checks all along that they are what they claim: connected and
// acknowledging throughout the first, never connected and storing throughout the second.
// Then every sample stored over the whole span arrives; after deduplication by (sensor,
// utc_ns) nothing is missing and nothing is there that was not stored; no gap event is
// stored or published; each message's samples are in time order; and per sensor the first
// arrivals are in order as the contract allows: the live stream and, after the outage, the
// backlog oldest first are each in time order, so no three samples arrive in decreasing
// order (two increasing runs interleaved, docs/uplink.md "Backlog and live data"). Alarms
// published meanwhile are retained, and every message satisfies docs/uplink.schema.json.
// A long real-time test (about 65 s): its own executable.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <functional>
#include <map>
#include <set>
#include <string>

#include "broker_fixture.hpp"
#include "daemon_fixture.hpp"
#include "plumb/time.hpp"
#include "uplink_test_util.hpp"

namespace {

using namespace plumb::testing;
using namespace std::chrono_literals;
using nlohmann::json;
using namespace plumb::testing::uplink;  // uplink_test_util.hpp

constexpr auto kPublishSpan = 20s;  // the spans
constexpr auto kOutageSpan = 30s;

// The longest strictly decreasing subsequence of v (O(n^2), n is a few hundred). Not inlined:
// g++ 12 -O2 then reports a false -Wfree-nonheap-object on the vector.
[[gnu::noinline]] std::size_t longest_decreasing(const std::vector<std::int64_t>& v) {
  std::vector<std::size_t> len(v.size(), 1);
  std::size_t best = v.empty() ? 0 : 1;
  for (std::size_t i = 0; i < v.size(); ++i)
    for (std::size_t k = 0; k < i; ++k)
      if (v[k] > v[i]) best = std::max(best, len[i] = std::max(len[i], len[k] + 1));
  return best;
}

// Holds a span of real time: looks at `holds` every 250 ms until `deadline` (steady clock)
// and returns the first look at which it did not hold (empty: it held throughout). The span
// is the deadline's, whatever each look costs.
std::string hold_until(std::chrono::steady_clock::time_point deadline,
                       const std::function<std::string()>& holds) {
  for (;;) {
    if (std::string why = holds(); !why.empty()) return why;
    const auto now = std::chrono::steady_clock::now();
    if (now >= deadline) return {};
    std::this_thread::sleep_for(
        std::min<std::chrono::steady_clock::duration>(250ms, deadline - now));
  }
}

// An alarm event as the alarms code stores it (kind text, JSON detail), and one whose detail
// is not JSON: both go on .../event, only the first is retained on .../alarm/<id>.
void store_alarm_events(const Daemon& d) {
  const std::string db = d.dir() / "state/plumb.db";
  ASSERT_EQ(
      std::system(
          ("sqlite3 -cmd '.timeout 5000' '" + db +
           "' \"INSERT INTO events(utc_ns, mono_ns, kind, sensor, detail) "
           "VALUES(1766500000000000000, 1, 'alarm_raised', 'jy', "
           "'{\\\"id\\\":\\\"tilt-L1\\\",\\\"kind\\\":\\\"tilt\\\",\\\"state\\\":\\\"raised\\\","
           "\\\"previous_state\\\":\\\"clear\\\",\\\"value\\\":0.31,\\\"limit\\\":0.3,\\\"unit\\\":"
           "\\\"deg\\\"}'), "
           "(1766500000000000001, 2, 'alarm_raised', 'jy', 'not json')\"")
              .c_str()),
      0);
}

// The stored events of kind `kind` (sqlite3 CLI).
int stored_events(const Daemon& d, const std::string& kind) {
  const std::string out = d.dir() / "events.txt";
  std::system(("sqlite3 -cmd '.timeout 5000' '" + d.dir() / "state/plumb.db" +
               "' \"SELECT COUNT(*) FROM events WHERE kind = '" + kind + "'\" > '" + out + "'")
                  .c_str());
  return std::stoi("0" + read_file(out));
}

// The broker and its subscriber are started by the fixture.
using UplinkOutageSpan = BrokerTest;

TEST_F(UplinkOutageSpan, TwentySecondsPublishingThirtyDownEverySampleArrivesInOrder) {
  Daemon d(uplink_section(broker_));
  ASSERT_TRUE(d.ready()) << d.log();
  ASSERT_TRUE(wait_until([&] { return status(d)["uplink"]["state"] == "connected"; }, 20s))
      << status(d).dump() << d.log();
  store_alarm_events(d);
  const std::int64_t span_start = plumb::utc_ns();

  // 20 s publishing: connected at every look, and the broker acknowledges as it goes.
  const std::int64_t acked_at_start = status(d)["uplink"].value("acked", std::int64_t{0});
  const std::string publishing =
      hold_until(std::chrono::steady_clock::now() + kPublishSpan, [&]() -> std::string {
        const auto u = status(d)["uplink"];
        return u.value("state", std::string()) == "connected" ? "" : u.dump();
      });
  ASSERT_EQ(publishing, "") << "the uplink left connected while publishing";
  EXPECT_GT(status(d)["uplink"].value("acked", std::int64_t{0}), acked_at_start + 10)
      << status(d).dump();

  // 30 s down, from the broker's stop: never connected, samples go on being stored.
  broker_.stop();
  const auto outage_end = std::chrono::steady_clock::now() + kOutageSpan;
  const std::size_t stored_at_stop = stored_samples(d).size();
  std::set<std::string> states_seen;
  const std::string outage = hold_until(outage_end, [&]() -> std::string {
    const auto u = status(d)["uplink"];
    const std::string state = u.value("state", std::string());
    states_seen.insert(state);
    return state == "connected" ? u.dump() : "";
  });
  ASSERT_EQ(outage, "") << "connected while the broker was stopped";
  EXPECT_TRUE(states_seen.count("backoff") || states_seen.count("connecting"))
      << fmt::format("{}", fmt::join(states_seen, ","));
  const auto during = status(d)["uplink"];
  EXPECT_GT(during["next_attempt_utc_ns"].get<std::int64_t>(), 0) << during.dump();
  // 30 s at 200 ms is 150 samples stored while the broker was away.
  EXPECT_GT(stored_samples(d).size(), stored_at_stop + 120);
  ASSERT_TRUE(broker_.start());
  ASSERT_TRUE(wait_until([&] { return status(d)["uplink"]["state"] == "connected"; }, 15s))
      << status(d).dump();

  // Everything stored up to 1 s before the reconnection plus 2 s (past the 300 ms settle and
  // the 1 s durability window) has to arrive: the backlog at 20 messages of 50 samples a
  // second. The condition, not a sleep, ends the wait.
  const std::int64_t t_check = plumb::utc_ns() + 1'000'000'000;
  std::size_t missing = 0, stored_in_span = 0, extra = 0;
  bool in_order = true;
  std::vector<std::int64_t> arrivals;
  // Tower values are stored once a minute and read once the next instant is stored (the
  // settle window, docs/uplink.md "Complete rows only"): the first goes out about 61 s after
  // the start, a few seconds after the backlog.
  const auto tower_arrived = [&] {
    for (const auto& [topic, j] : broker_.received())
      if (topic == "plumb/v1/limits/tower" && !j["values"].empty()) return true;
    return false;
  };
  ASSERT_TRUE(wait_until(
      [&] {
        // Arrivals first: a sample is published only once committed, so every arrival read
        // here is in the store read after it (read the other way round, a sample committed
        // and published between the two reads looked like one that was never stored).
        const auto got = first_arrivals(broker_, &in_order);
        const auto stored = stored_samples(d);
        if (stored.empty() || stored.back() < t_check) return false;  // not yet stored that far
        arrivals = got.empty() ? std::vector<std::int64_t>{} : got.begin()->second;
        const std::set<std::int64_t> u(arrivals.begin(), arrivals.end());
        const std::set<std::int64_t> s(stored.begin(), stored.end());
        missing = stored_in_span = extra = 0;
        for (auto t : stored) {
          if (t >= t_check) continue;
          ++stored_in_span;
          missing += u.count(t) == 0;
        }
        for (auto t : u) extra += s.count(t) == 0;
        return missing == 0 && tower_arrived();
      },
      40s))
      << missing << " of " << stored_in_span << " stored samples never arrived; tower values "
      << (tower_arrived() ? "arrived" : "did not arrive");
  EXPECT_EQ(extra, 0u) << "samples that were not stored";
  EXPECT_TRUE(in_order) << "a message's samples out of order";
  // 20 s + 30 s + the reconnection at 200 ms: about 260 samples.
  EXPECT_GT(stored_in_span, 230u);
  // Before the outage (past the start's own short backlog) the arrivals are one increasing
  // run; over the whole span at most two interleaved ones (the live stream and the backlog).
  std::vector<std::int64_t> before;
  for (auto t : arrivals)
    if (t > span_start + 3'000'000'000 && t < span_start + 15'000'000'000) before.push_back(t);
  EXPECT_GT(before.size(), 50u);
  EXPECT_TRUE(std::is_sorted(before.begin(), before.end()));
  EXPECT_LE(longest_decreasing(arrivals), 2u);
  // No gap: nothing was pruned before it could be sent.
  EXPECT_EQ(stored_events(d, "gap"), 0);
  ASSERT_EQ(d.stop(), 0);

  // The messages: the alarm retained on its topic, the plain event on .../event only, the
  // status online, tower values, no gap event; the JSON Schema of docs/uplink.schema.json holds for
  // all.
  bool alarm = false, plain_event = false, alarm_topic_for_non_json = false, online = false;
  bool gap = false, tower = false;
  for (const auto& [topic, j] : broker_.received()) {
    if (topic == "plumb/v1/limits/alarm/tilt-L1") alarm = j["state"] == "raised";
    if (topic.find("/alarm/") != std::string::npos && topic != "plumb/v1/limits/alarm/tilt-L1")
      alarm_topic_for_non_json = true;
    if (topic == "plumb/v1/limits/event") {
      for (const auto& e : j["events"]) {
        plain_event |= e["detail"] == "not json";
        gap |= e["kind"] == "gap";
      }
    }
    if (topic == "plumb/v1/limits/status") online |= j["state"] == "online";
    if (topic == "plumb/v1/limits/tower") tower |= !j["values"].empty();
  }
  EXPECT_TRUE(alarm);
  EXPECT_TRUE(plain_event);
  EXPECT_FALSE(alarm_topic_for_non_json);
  EXPECT_TRUE(online);
  EXPECT_FALSE(gap);
  EXPECT_TRUE(tower) << "no tower values on .../tower";
  // MQTT 5 on the wire (the default): mosquitto's log names the protocol (p5).
  EXPECT_NE(broker_.log().find("as plumb-limits (p5,"), std::string::npos) << broker_.log();
  const std::string cmd = std::string("python3 '") + PLUMB_SOURCE_DIR +
                          "/tests/uplink/validate_payloads.py' '" + PLUMB_SOURCE_DIR +
                          "/docs/uplink.schema.json' '" + broker_.received_path() + "' --min 20";
  EXPECT_EQ(std::system(cmd.c_str()), 0);
  // The retained alarm is there for a client that subscribes later.
  const std::string late = broker_.path("late.txt");
  std::system(fmt::format("timeout 5 mosquitto_sub -h 127.0.0.1 -p {} --cafile '{}' -u sub -P "
                          "sub-secret -t 'plumb/v1/limits/alarm/#' -C 1 -W 4 > '{}'",
                          broker_.port(), broker_.ca(), late)
                  .c_str());
  EXPECT_NE(read_file(late).find("tilt-L1"), std::string::npos);
}

}  // namespace
