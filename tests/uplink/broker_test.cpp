// SPDX-License-Identifier: Apache-2.0
// The uplink against the real Debian mosquitto (TLS from a CA made here, a password file):
// an outage loses nothing, a SIGKILL during the backlog loses nothing, wrong credentials back
// off, alarms are retained (docs/uplink.md "Tests"). Skipped when /usr/sbin/mosquitto is
// absent.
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

TEST_F(UplinkBroker, AnOutageOfTheBrokerLosesNoSampleAndAlarmsAreRetained) {
  Daemon d(uplink_section(broker_, broker_.path("gateway.pw")));
  ASSERT_TRUE(d.ready()) << d.log();
  ASSERT_TRUE(wait_until([&] { return status(d)["uplink"]["state"] == "connected"; }, 20s))
      << status(d).dump() << d.log();
  // An alarm event as the alarms code stores it (kind text, JSON detail), and one whose
  // detail is not JSON: both on .../event, only the first retained on .../alarm/<id>.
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
  std::this_thread::sleep_for(5s);  // publishing: the span before the outage
  broker_.stop();
  ASSERT_TRUE(wait_until([&] { return status(d)["uplink"]["state"] != "connected"; }, 10s));
  std::this_thread::sleep_for(8s);  // the outage: samples go on being stored
  const auto during = status(d)["uplink"];
  EXPECT_TRUE(during["state"] == "backoff" || during["state"] == "connecting") << during.dump();
  EXPECT_GT(during["next_attempt_utc_ns"].get<std::int64_t>(), 0);
  ASSERT_TRUE(broker_.start());
  ASSERT_TRUE(wait_until([&] { return status(d)["uplink"]["state"] == "connected"; }, 15s))
      << status(d).dump();
  std::this_thread::sleep_for(4s);  // the live span after the outage
  // Everything stored up to 2 s ago (beyond the settle window and the 1 s durability window)
  // has arrived: before, during and after the outage, no gap.
  const std::int64_t t_check = plumb::utc_ns() - 2'000'000'000;
  std::size_t missing = 0, stored_before = 0;
  const auto count_missing = [&] {
    const auto stored = stored_samples(d);
    const auto got = received_samples(broker_);
    std::set<std::int64_t> u;
    if (!got.empty()) u.insert(got.begin()->second.begin(), got.begin()->second.end());
    missing = 0;
    stored_before = 0;
    for (auto t : stored) {
      if (t >= t_check) continue;
      ++stored_before;
      missing += u.count(t) == 0;
    }
    return missing == 0;
  };
  EXPECT_TRUE(wait_until(count_missing, 20s)) << missing << " of " << stored_before << " missing";
  EXPECT_GT(stored_before, 60u) << "5 s + 8 s + 4 s at 200 ms";
  ASSERT_EQ(d.stop(), 0);
  // Messages: each in order; the JSON Schema of docs/uplink.schema.json holds for all.
  bool alarm = false, plain_event = false, alarm_topic_for_non_json = false, online = false;
  for (const auto& [topic, j] : broker_.received()) {
    if (j.contains("samples")) {
      for (std::size_t i = 1; i < j["samples"].size(); ++i)
        EXPECT_LT(j["samples"][i - 1]["utc_ns"], j["samples"][i]["utc_ns"]);
    }
    if (topic == "plumb/v1/limits/alarm/tilt-L1") alarm = j["state"] == "raised";
    if (topic.find("/alarm/") != std::string::npos && topic != "plumb/v1/limits/alarm/tilt-L1")
      alarm_topic_for_non_json = true;
    if (topic == "plumb/v1/limits/event") {
      for (const auto& e : j["events"]) plain_event |= e["detail"] == "not json";
    }
    if (topic == "plumb/v1/limits/status") online |= j["state"] == "online";
  }
  EXPECT_TRUE(alarm);
  EXPECT_TRUE(plain_event);
  EXPECT_FALSE(alarm_topic_for_non_json);
  EXPECT_TRUE(online);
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
