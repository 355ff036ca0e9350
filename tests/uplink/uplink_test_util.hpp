// SPDX-License-Identifier: Apache-2.0
// Helpers of the uplink tests against the real mosquitto (broker_test.cpp,
// outage_span_test.cpp, clock_step_uplink_test.cpp): the fixture that starts the broker and
// its subscriber, the [uplink] section, status, the stored and the received samples.
#pragma once

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "broker_fixture.hpp"
#include "daemon_fixture.hpp"
#include "wait.hpp"

namespace plumb::testing::uplink {

using namespace std::chrono_literals;
using nlohmann::json;

// The [uplink] section for broker `b`, logging in as "plumb" with `password_file`; `extra`
// (whole lines) ends it.
inline std::string uplink_section(const Broker& b, const std::string& password_file,
                                  const std::string& extra = "", int batch_max_records = 50,
                                  double backlog_rate = 20) {
  return fmt::format(R"(
[uplink]
broker_host = "127.0.0.1"
broker_port = {}
ca_file = "{}"
username = "plumb"
password_file = "{}"
publish = "samples"
publish_interval_s = 0
read_interval_ms = 100
settle_ms = 300
reconnect_initial_s = 1
reconnect_max_s = 2
batch_max_records = {}
backlog_rate_msgs_per_s = {}
)",
                     b.port(), b.ca(), password_file, batch_max_records, backlog_rate) +
         extra;
}

// The [uplink] section with the right password (the broker's gateway.pw) and the defaults.
inline std::string uplink_section(const Broker& b) {
  return uplink_section(b, b.path("gateway.pw"));
}

inline json status(const Daemon& d) {
  auto r = request(d.socket(), "status", {}, 5s);
  return r && r->value("ok", false) ? (*r)["result"] : json();
}

// Polls every 100 ms for at most `limit`.
inline bool wait_until(const std::function<bool()>& f, std::chrono::seconds limit) {
  return eventually(f, limit, 100ms);
}

// sensor -> utc_ns of every sample received on .../samples (with duplicates).
inline std::map<std::string, std::vector<std::int64_t>> received_samples(const Broker& b) {
  std::map<std::string, std::vector<std::int64_t>> out;
  for (const auto& [topic, j] : b.received()) {
    if (topic.size() < 8 || topic.substr(topic.size() - 8) != "/samples" || !j.contains("samples"))
      continue;
    for (const auto& s : j["samples"]) out[j["sensor"]].push_back(s["utc_ns"].get<std::int64_t>());
  }
  return out;
}

// The stored samples' times (sqlite3 CLI: the file as the writer left it).
inline std::vector<std::int64_t> stored_samples(const Daemon& d) {
  const std::string out = d.dir() / "stored.txt";
  std::system(("sqlite3 '" + d.dir() / "state/plumb.db" +
               "' 'SELECT utc_ns FROM samples ORDER BY utc_ns' > '" + out + "'")
                  .c_str());
  std::vector<std::int64_t> v;
  std::ifstream in(out);
  std::int64_t t = 0;
  while (in >> t) v.push_back(t);
  return v;
}

// sensor -> utc_ns of each sample, in arrival order, the first arrival of each only.
inline std::map<std::string, std::vector<std::int64_t>> first_arrivals(const Broker& b,
                                                                       bool* in_order) {
  std::map<std::string, std::vector<std::int64_t>> out;
  std::map<std::string, std::set<std::int64_t>> seen;
  *in_order = true;
  for (const auto& [topic, j] : b.received()) {
    if (topic.size() < 8 || topic.substr(topic.size() - 8) != "/samples" || !j.contains("samples"))
      continue;
    const std::string sensor = j["sensor"].get<std::string>();
    std::int64_t prev = -1;
    for (const auto& s : j["samples"]) {
      const std::int64_t t = s["utc_ns"].get<std::int64_t>();
      if (t <= prev) *in_order = false;  // within one message: strictly increasing
      prev = t;
      if (seen[sensor].insert(t).second) out[sensor].push_back(t);
    }
  }
  return out;
}

// The real mosquitto, started with its subscriber subscribed (a persistent session exists)
// before the test; the test is skipped where mosquitto is not installed.
class BrokerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!have_mosquitto()) GTEST_SKIP() << kMosquitto << " is absent (Debian package mosquitto)";
    ASSERT_TRUE(broker_.ok()) << read_file(broker_.path("setup.log"));
    ASSERT_TRUE(broker_.start()) << broker_.log();
    broker_.start_subscriber();
    // Subscribed (a persistent session exists) before any test stops the broker.
    ASSERT_TRUE(wait_for_text(broker_.path("broker.err"), "Sending SUBACK to plumb-test-sub", 10s))
        << broker_.log();
  }
  Broker broker_;
};

}  // namespace plumb::testing::uplink
