// SPDX-License-Identifier: Apache-2.0
// The uplink against the real Debian mosquitto (TLS from a CA made here, a password file):
// a SIGKILL during the backlog loses nothing (and the broker sends the last will), wrong
// credentials back off (docs/uplink.md "Tests"; the outage and the retained alarms are
// outage_span_test.cpp's). Skipped when /usr/sbin/mosquitto is absent.
#include <fmt/format.h>
#include <gtest/gtest.h>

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
using UplinkBroker = BrokerTest;

TEST_F(UplinkBroker, SigkillDuringTheBacklogLosesNothing) {
  broker_.stop();  // a backlog builds while the broker is away
  // A slow backlog: 2 samples per message, 2 messages per second (live data meanwhile).
  Daemon d(uplink_section(broker_, broker_.path("gateway.pw"), "max_inflight = 4\n", 2, 2.0));
  ASSERT_TRUE(d.ready()) << d.log();
  std::this_thread::sleep_for(6s);  // about 30 samples, 15 backlog messages, 7 s to send
  ASSERT_TRUE(broker_.start());
  ASSERT_TRUE(
      wait_until([&] { return status(d)["uplink"]["acked"].get<std::int64_t>() >= 6; }, 15s))
      << status(d).dump() << d.log();
  const auto before_kill = status(d)["uplink"];
  EXPECT_GT(before_kill["backlog_samples"].get<std::int64_t>(), 4) << "killed during the backlog";
  ASSERT_TRUE(d.kill_and_restart()) << d.log();
  ASSERT_TRUE(wait_until(
      [&] {
        const auto s = status(d)["uplink"];
        return s["state"] == "connected" && s["backlog_samples"].get<std::int64_t>() < 10;
      },
      30s))
      << status(d).dump();
  std::this_thread::sleep_for(2s);
  // The last durability window and settle window before the stop are committed by the stop
  // itself, after the uplink has gone: they go out at the next start, not counted here.
  const std::int64_t t_stop = plumb::utc_ns() - 3'000'000'000;
  ASSERT_EQ(d.stop(), 0);
  std::size_t duplicates = 0;
  // Everything stored before the kill and after it arrived (the SIGKILL lost only samples
  // that were never committed: those are not in the database either).
  const auto stored = stored_samples(d);
  const auto got = received_samples(broker_).begin()->second;
  std::set<std::int64_t> u(got.begin(), got.end());
  std::size_t missing = 0;
  for (auto t : stored) missing += t < t_stop && u.count(t) == 0;
  EXPECT_EQ(missing, 0u) << stored.size() << " stored, " << u.size() << " received";
  duplicates = got.size() - u.size();
  // QoS 1 duplicates: what was published after the last stored cursor (committed within the
  // 1 s durability window of this test, enqueued at most once a second) and in flight.
  // At 2 records a message and 2 backlog messages/s plus the live ones (about 5 samples/s):
  // 3 s of sending at most, and the window of 4 messages.
  EXPECT_LE(duplicates, static_cast<std::size_t>(3 * 10 + 4 * 2)) << duplicates;
  RecordProperty("duplicates", static_cast<int>(duplicates));
  // The last will: the broker published "offline" for the killed gateway (retained), and the
  // restarted one "online" after it.
  bool will = false, online_after = false;
  for (const auto& [topic, j] : broker_.received()) {
    if (topic != "plumb/v1/limits/status") continue;
    if (j["state"] == "offline" && j.value("reason", std::string()) == "connection lost")
      will = true;
    else if (will && j["state"] == "online")
      online_after = true;
  }
  EXPECT_TRUE(will) << "no last will after the SIGKILL";
  EXPECT_TRUE(online_after);
}

TEST_F(UplinkBroker, WrongCredentialsGiveAClearStatusAnEventAndABackOff) {
  Daemon d(uplink_section(broker_, broker_.path("wrong.pw"), "auth_retry_s = 60\n"));
  ASSERT_TRUE(d.ready()) << d.log();
  ASSERT_TRUE(wait_until([&] { return status(d)["uplink"]["state"] == "auth_failed"; }, 15s))
      << status(d).dump();
  const auto u = status(d)["uplink"];
  EXPECT_NE(u["last_error"].get<std::string>().find("CONNACK"), std::string::npos) << u.dump();
  EXPECT_GT(u["next_attempt_utc_ns"].get<std::int64_t>(), plumb::utc_ns() + 40'000'000'000)
      << "at least 60 s less 20 % jitter";
  std::this_thread::sleep_for(4s);
  EXPECT_EQ(status(d)["uplink"]["state"], "auth_failed");
  auto ev = request(d.socket(), "events", {}, 5s);
  ASSERT_TRUE(ev);
  EXPECT_NE(ev->dump().find("uplink_auth_failed"), std::string::npos) << ev->dump();
  // One attempt in these seconds, not a loop: the broker refused the gateway once.
  const std::string log = broker_.log();
  std::size_t refused = 0;
  for (auto p = log.find("disconnected, not authorised"); p != std::string::npos;
       p = log.find("disconnected, not authorised", p + 1))
    ++refused;
  EXPECT_EQ(refused, 1u) << log;
}

}  // namespace
