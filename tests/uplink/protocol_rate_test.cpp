// SPDX-License-Identifier: Apache-2.0
// Issue 14 against the real mosquitto with MQTT 3.1.1 (the other broker tests use MQTT 5, the
// default): refused credentials (CONNACK return code 5) give auth_failed while a backlog
// builds; a password file corrected meanwhile is read at the next attempt, without a restart
// (docs/uplink.md "Password"); then the backlog goes out oldest first at its rate cap
// (`backlog_rate_msgs_per_s`, a token bucket of as many tokens), while the live stream keeps
// flowing: live samples arrive before the backlog is done (docs/uplink.md "Backlog and live
// data"). A subscriber of its own stamps each message's arrival (mosquitto_sub -F %U) on a
// broker that runs throughout, so the arrival times are the broker's delivery times.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "broker_fixture.hpp"
#include "daemon_fixture.hpp"
#include "plumb/time.hpp"
#include "uplink_test_util.hpp"

namespace {

using namespace plumb::testing;
using namespace std::chrono_literals;
using nlohmann::json;
using namespace plumb::testing::uplink;  // uplink_test_util.hpp

constexpr double kRateMsgsPerS = 2.0;  // the configured cap, and the bucket's size
constexpr auto kRefusedSpan = 8s;      // the backlog: about 40 samples, 20 messages of 2

struct Arrival {
  double at_s = 0;  // the subscriber's clock, Unix seconds
  std::vector<std::int64_t> samples_utc_ns;
};

// The samples messages the timed subscriber got, in arrival order.
std::vector<Arrival> timed_arrivals(const std::string& path) {
  std::vector<Arrival> out;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    const auto t1 = line.find('\t');
    const auto t2 = t1 == std::string::npos ? t1 : line.find('\t', t1 + 1);
    if (t2 == std::string::npos) continue;
    const std::string topic = line.substr(t1 + 1, t2 - t1 - 1);
    if (topic.size() < 8 || topic.substr(topic.size() - 8) != "/samples") continue;
    const auto j = json::parse(line.substr(t2 + 1), nullptr, false);
    if (j.is_discarded() || !j.contains("samples")) continue;
    Arrival a;
    a.at_s = std::stod(line.substr(0, t1));
    for (const auto& s : j["samples"]) a.samples_utc_ns.push_back(s["utc_ns"].get<std::int64_t>());
    if (!a.samples_utc_ns.empty()) out.push_back(std::move(a));
  }
  return out;
}

using UplinkMqtt311 = BrokerTest;

TEST_F(UplinkMqtt311, RefusedThenAcceptedAndTheBacklogKeepsItsRateCap) {
  const std::string timed = broker_.path("timed.txt");
  Child sub(broker_.subscriber_argv("plumb-timed-sub", "plumb/v1/#", "%U\t%t\t%p"), {}, timed,
            broker_.path("timed.err"));
  ASSERT_TRUE(wait_for_text(broker_.path("broker.err"), "Sending SUBACK to plumb-timed-sub", 10s))
      << broker_.log();
  TempDir pw_dir;
  const std::string pw = pw_dir / "gateway.pw";
  std::ofstream(pw) << "not-the-password\n";
  Daemon d(
      uplink_section(broker_, pw, "protocol = \"3.1.1\"\nauth_retry_s = 1\n", 2, kRateMsgsPerS));
  ASSERT_TRUE(d.ready()) << d.log();
  ASSERT_TRUE(wait_until([&] { return status(d)["uplink"]["state"] == "auth_failed"; }, 15s))
      << status(d).dump() << d.log();
  const auto refused = status(d)["uplink"];
  EXPECT_NE(refused["broker"].get<std::string>().find("MQTT 3.1.1"), std::string::npos)
      << refused.dump();
  EXPECT_NE(refused["last_error"].get<std::string>().find("CONNACK"), std::string::npos)
      << refused.dump();
  // The refused span, held by its deadline: never connected while the password is wrong.
  const auto end = std::chrono::steady_clock::now() + kRefusedSpan;
  while (std::chrono::steady_clock::now() < end) {
    ASSERT_NE(status(d)["uplink"]["state"], "connected");
    std::this_thread::sleep_for(250ms);
  }
  std::ofstream(pw) << "gateway-secret\n";  // read at the next attempt
  ASSERT_TRUE(wait_until([&] { return status(d)["uplink"]["state"] == "connected"; }, 15s))
      << status(d).dump() << d.log();
  const std::int64_t connected_utc_ns = plumb::utc_ns();
  // The backlog is everything stored before the connection: wait until all of it arrived.
  std::size_t missing = 0, checked = 0;
  ASSERT_TRUE(wait_until(
      [&] {
        std::set<std::int64_t> got;
        for (const auto& a : timed_arrivals(timed))
          got.insert(a.samples_utc_ns.begin(), a.samples_utc_ns.end());
        missing = checked = 0;
        for (auto t : stored_samples(d)) {
          if (t >= connected_utc_ns - 1'000'000'000) continue;
          ++checked;
          missing += got.count(t) == 0;
        }
        return checked > 0 && missing == 0;
      },
      40s))
      << missing << " of " << checked << " backlog samples never arrived";
  EXPECT_GT(checked, 30u) << "8 s refused at 200 ms";
  ASSERT_EQ(d.stop(), 0);

  // Backlog messages: every sample stamped 3 s before the connection was seen (the head at
  // the connection is the newest committed row less the settle window, and rows commit every
  // 1 s); live ones: every sample stamped after it.
  std::vector<double> backlog_at;
  double first_live_at = -1;
  for (const auto& a : timed_arrivals(timed)) {
    if (a.samples_utc_ns.back() < connected_utc_ns - 3'000'000'000) {
      backlog_at.push_back(a.at_s);
    } else if (a.samples_utc_ns.front() > connected_utc_ns && first_live_at < 0) {
      first_live_at = a.at_s;
    }
  }
  ASSERT_GT(backlog_at.size(), 12u);
  // The cap: any run of backlog messages i..k took at least (k - i + 1 - bucket) / rate, less
  // 0.3 s of delivery jitter. Without the cap, 20 messages go out within a few 100 ms reads.
  std::sort(backlog_at.begin(), backlog_at.end());
  double worst_s = 1e9;
  for (std::size_t i = 0; i < backlog_at.size(); ++i)
    for (std::size_t k = i + 1; k < backlog_at.size(); ++k) {
      const double need_s = (static_cast<double>(k - i + 1) - kRateMsgsPerS) / kRateMsgsPerS;
      worst_s = std::min(worst_s, backlog_at[k] - backlog_at[i] - need_s);
    }
  EXPECT_GT(worst_s, -0.3) << "backlog messages faster than " << kRateMsgsPerS << "/s";
  const double backlog_s = backlog_at.back() - backlog_at.front();
  EXPECT_GT(backlog_s,
            (static_cast<double>(backlog_at.size()) - kRateMsgsPerS) / kRateMsgsPerS - 0.3);
  // New data kept flowing meanwhile: a live message came before the backlog's last one.
  EXPECT_GT(first_live_at, 0) << "no live message";
  EXPECT_LT(first_live_at, backlog_at.back()) << "the live stream waited for the backlog";
  // MQTT 3.1.1 on the wire: mosquitto logs each client's protocol as its own enum (p1 MQTT
  // 3.1, p2 3.1.1, p5 5.0; mosquitto's mosquitto__protocol).
  const std::string log = broker_.log();
  EXPECT_NE(log.find("as plumb-limits (p2,"), std::string::npos) << log;
  std::fprintf(stderr, "uplink backlog: %zu messages in %.2f s (cap %.1f/s), worst margin %.2f s\n",
               backlog_at.size(), backlog_s, kRateMsgsPerS, worst_s);
  RecordProperty("backlog_messages", static_cast<int>(backlog_at.size()));
  RecordProperty("backlog_ms", static_cast<int>(backlog_s * 1000));
}

}  // namespace
