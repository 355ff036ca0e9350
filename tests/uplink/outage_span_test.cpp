// SPDX-License-Identifier: Apache-2.0
// Issue 14's outage, at the spans (docs/uplink.md "Tests"): the real plumbd publishes
// to the real mosquitto (TLS from a CA made by the fixture, a password file) for 20 s, the
// broker is stopped for 30 s, then started again. Every sample stored over the whole span
// arrives; after deduplication by (sensor, utc_ns) nothing is missing and nothing is there
// that was not stored; each message's samples are in time order; and per sensor the first
// arrivals are in order as the contract allows: the live stream and, after the outage, the
// backlog oldest first are each in time order, so no three samples arrive in decreasing
// order (the arrivals are two increasing runs interleaved, docs/uplink.md "Backlog and live
// data"). A long real-time test (about 65 s): its own executable.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <functional>
#include <map>
#include <set>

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

// The broker and its subscriber are started by the fixture.
using UplinkOutageSpan = BrokerTest;

TEST_F(UplinkOutageSpan, TwentySecondsPublishingThirtyDownEverySampleArrivesInOrder) {
  Daemon d(uplink_section(broker_));
  ASSERT_TRUE(d.ready()) << d.log();
  ASSERT_TRUE(wait_until([&] { return status(d)["uplink"]["state"] == "connected"; }, 20s))
      << status(d).dump() << d.log();
  const std::int64_t span_start = plumb::utc_ns();
  std::this_thread::sleep_for(kPublishSpan);  // the span itself: publishing
  broker_.stop();
  ASSERT_TRUE(wait_until([&] { return status(d)["uplink"]["state"] != "connected"; }, 10s));
  std::this_thread::sleep_for(kOutageSpan);  // the span itself: the broker away
  const std::string during = status(d)["uplink"].value("state", std::string());
  EXPECT_TRUE(during == "backoff" || during == "connecting") << during;
  ASSERT_TRUE(broker_.start());
  ASSERT_TRUE(wait_until([&] { return status(d)["uplink"]["state"] == "connected"; }, 15s))
      << status(d).dump();
  // Everything stored up to 2 s after the reconnection (past the 300 ms settle and the 1 s
  // durability window) has to arrive, the backlog at 20 messages of 50 samples a second.
  std::this_thread::sleep_for(3s);
  const std::int64_t t_check = plumb::utc_ns() - 1'000'000'000;
  std::size_t missing = 0, stored_in_span = 0, extra = 0;
  bool in_order = true;
  std::vector<std::int64_t> arrivals;
  ASSERT_TRUE(wait_until(
      [&] {
        const auto stored = stored_samples(d);
        const auto got = first_arrivals(broker_, &in_order);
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
        return missing == 0;
      },
      30s))
      << missing << " of " << stored_in_span << " stored samples never arrived";
  EXPECT_EQ(extra, 0u) << "samples that were not stored";
  EXPECT_TRUE(in_order) << "a message's samples out of order";
  // 20 s + 30 s + 3 s at 200 ms: about 265 samples.
  EXPECT_GT(stored_in_span, 230u);
  // Before the outage (past the start's own short backlog) the arrivals are one increasing
  // run; over the whole span at most two interleaved ones (the live stream and the backlog).
  std::vector<std::int64_t> before;
  for (auto t : arrivals)
    if (t > span_start + 3'000'000'000 && t < span_start + 15'000'000'000) before.push_back(t);
  EXPECT_TRUE(std::is_sorted(before.begin(), before.end()));
  EXPECT_LE(longest_decreasing(arrivals), 2u);
  ASSERT_EQ(d.stop(), 0);
}

}  // namespace
