// SPDX-License-Identifier: Apache-2.0
// Helpers of the uplink tests against the real mosquitto that this session added
// (outage_span_test.cpp, clock_step_uplink_test.cpp): the [uplink] section, status, the stored
// and the received samples.
#pragma once

#include <fmt/format.h>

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

namespace plumb::testing::uplink {

using namespace std::chrono_literals;
using nlohmann::json;

inline std::string uplink_section(const Broker& b) {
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
batch_max_records = 50
backlog_rate_msgs_per_s = 20
)",
                     b.port(), b.ca(), b.path("gateway.pw"));
}

inline json status(const Daemon& d) {
  auto r = request(d.socket(), "status", {}, 5s);
  return r && r->value("ok", false) ? (*r)["result"] : json();
}

inline bool wait_until(const std::function<bool()>& f, std::chrono::seconds limit) {
  const auto end = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < end) {
    if (f()) return true;
    std::this_thread::sleep_for(100ms);
  }
  return f();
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

}  // namespace plumb::testing::uplink
