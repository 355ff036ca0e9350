// SPDX-License-Identifier: Apache-2.0
// Issue 14: the broker's host name is resolved off the main loop (docs/uplink.md "Client",
// daemon/src/uplink_connect.hpp). The real plumbd, with an LD_PRELOAD shim whose getaddrinfo
// takes 8 s for the broker's name and then fails (a resolver that does not answer), answers
// every `status` request promptly meanwhile: before the fix each attempt held the main loop
// for the whole lookup. The uplink says `connecting` while the name resolves, then backs off
// with the resolver's error, and tries again.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>

#include "daemon_fixture.hpp"

namespace {

using namespace plumb::testing;
using namespace std::chrono_literals;
using nlohmann::json;

constexpr const char* kUplink = R"(
[uplink]
broker_host = "broker.slow-dns.test"
broker_port = 1883
allow_insecure = true
read_interval_ms = 100
reconnect_initial_s = 1
reconnect_max_s = 2
)";

TEST(UplinkSlowResolver, SocketAnswersWhileTheBrokerNameResolves) {
  Daemon d(kUplink, {{"LD_PRELOAD", PLUMB_SLOW_RESOLVER_SHIM},
                     {"PLUMB_SLOW_RESOLVE_MS", "8000"},
                     // The shim comes before ASan's runtime in the preload list.
                     {"ASAN_OPTIONS", "verify_asan_link_order=0"}});
  ASSERT_TRUE(d.ready()) << d.log();
  // 20 s of status requests, one every 100 ms: two lookups of 8 s and the back-off between.
  double worst_s = 0.0;
  int answered = 0, connecting = 0, backoff = 0;
  std::string last_error;
  const auto end = std::chrono::steady_clock::now() + 20s;
  while (std::chrono::steady_clock::now() < end) {
    const auto t0 = std::chrono::steady_clock::now();
    auto r = request(d.socket(), "status", {}, 15s);
    const double took_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ASSERT_TRUE(r && r->value("ok", false)) << d.log();
    worst_s = std::max(worst_s, took_s);
    ++answered;
    const auto& u = (*r)["result"]["uplink"];
    connecting += u["state"] == "connecting";
    if (u["state"] == "backoff") {
      ++backoff;
      last_error = u.value("last_error", "");
    }
    std::this_thread::sleep_for(100ms);
  }
  std::fprintf(stderr, "slow resolver: %d status replies, worst %.3f s\n", answered, worst_s);
  RecordProperty("worst_status_s", std::to_string(worst_s));
  // A lookup holds nothing: the slowest reply is far below the 8 s lookup (a loaded 2-core
  // CI machine, ASan: 2 s of slack).
  EXPECT_LT(worst_s, 2.0);
  EXPECT_GT(answered, 60);
  EXPECT_GT(connecting, 10) << "connecting while the name resolves";
  EXPECT_GT(backoff, 0) << "the failed lookup backs off";
  EXPECT_NE(last_error.find("broker.slow-dns.test"), std::string::npos) << last_error;
}

}  // namespace
