// SPDX-License-Identifier: Apache-2.0
// Reconnection back-off and the backlog rate cap, in virtual time (docs/uplink.md
// "Reconnecting"): a broker that refuses the credentials for a day is tried a bounded
// number of times, never in a loop.
#include "plumb/uplink/backoff.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <vector>

namespace {

using plumb::uplink::BackoffOptions;
using plumb::uplink::Failure;
using plumb::uplink::RateLimiter;
using plumb::uplink::ReconnectBackoff;
using namespace std::chrono_literals;
using plumb::MonoTime;
using plumb::Nanos;

// Whole seconds of a delay (the doubling's delays are whole seconds without jitter).
std::int64_t whole_s(Nanos d) {
  return std::chrono::duration_cast<std::chrono::seconds>(d).count();
}

TEST(UplinkBackoff, DoublesFromTheFirstDelayUpToTheCap) {
  BackoffOptions o;
  o.jitter = 0;
  ReconnectBackoff b(o);
  MonoTime now{};
  std::vector<std::int64_t> delays;
  for (int i = 0; i < 12; ++i) {
    const MonoTime next = b.failed(now, Failure::network);
    delays.push_back(whole_s(next - now));
    now = next;
  }
  EXPECT_EQ(delays, (std::vector<std::int64_t>{1, 2, 4, 8, 16, 32, 64, 128, 256, 300, 300, 300}));
}

TEST(UplinkBackoff, RefusedCredentialsForADayCostFewAttempts) {
  BackoffOptions o;  // defaults: auth 60 s first, cap 300 s, jitter 20 %
  ReconnectBackoff b(o);
  MonoTime now{};
  int attempts = 0;
  Nanos shortest = Nanos::max();
  while (now < MonoTime{} + 24h) {
    ++attempts;  // an attempt at `now`, refused
    const MonoTime next = b.failed(now, Failure::auth);
    shortest = std::min<Nanos>(shortest, next - now);
    now = next;
  }
  // 60, 120, 240, then 300 s (less at most 20 %): a day is at most 86400 / 240 + 4 attempts.
  EXPECT_GE(shortest, 48s);
  EXPECT_LE(attempts, 86'400 / 240 + 4);
  EXPECT_GE(attempts, 86'400 / 300);
}

TEST(UplinkBackoff, JitterSpreadsWithinTheBoundAndDependsOnTheSeed) {
  BackoffOptions o;
  o.seed = 7;
  ReconnectBackoff a(o);
  o.seed = 8;
  ReconnectBackoff c(o);
  bool differ = false;
  for (int i = 1; i <= 20; ++i) {
    const Nanos nominal = a.nominal_delay(i, Failure::network);
    const Nanos da = a.failed(MonoTime{}, Failure::network) - MonoTime{};
    const Nanos dc = c.failed(MonoTime{}, Failure::network) - MonoTime{};
    EXPECT_LE(da, nominal);
    EXPECT_GE(da, nominal * 8 / 10);
    differ |= da != dc;
  }
  EXPECT_TRUE(differ);
}

TEST(UplinkBackoff, AStableConnectionResetsTheDoublingAShortOneDoesNot) {
  BackoffOptions o;
  o.jitter = 0;
  ReconnectBackoff b(o);
  MonoTime now{};
  for (int i = 0; i < 5; ++i) now = b.failed(now, Failure::network);  // 1+2+4+8+16
  b.connected(now);
  // Lost after 5 s: a broker that accepts and drops at once keeps doubling (32 s).
  MonoTime next = b.lost(now + 5s);
  EXPECT_EQ(next - (now + 5s), 32s);
  now = next;
  b.connected(now);
  next = b.lost(now + 120s);  // stable for 2 min: back to the first delay
  EXPECT_EQ(next - (now + 120s), 1s);
}

TEST(UplinkRate, TokenBucketCapsTheBacklog) {
  RateLimiter r(5.0, 5.0);
  MonoTime now{};
  int sent = 0;
  // 60 virtual seconds, asking every 10 ms.
  for (; now <= MonoTime{} + 60s; now += 10ms) {
    const int n = r.available(now);
    if (n > 0) {
      r.take(1);
      ++sent;
    }
  }
  EXPECT_GE(sent, 5 * 60);
  EXPECT_LE(sent, 5 * 60 + 5 + 1);  // the rate plus the initial burst
  EXPECT_LE(r.next_token(now) - now, 200ms) << "one token per 200 ms";
}

}  // namespace
