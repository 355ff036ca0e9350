// SPDX-License-Identifier: Apache-2.0
// The [uplink] section (uplink_config.hpp, docs/uplink.md "Configuration").
#include "uplink_config.hpp"

#include <fmt/format.h>

#include <set>

namespace plumb::config {
namespace {

int line_of(const toml::node& n) { return static_cast<int>(n.source().begin.line); }

class Keys {
 public:
  Keys(const toml::table& t,
       const std::function<void(int, std::string_view, std::string_view)>& problem)
      : t_(t), problem_(problem) {}

  const toml::node* get(std::string_view key) {
    used_.emplace(key);
    return t_.get(key);
  }
  void text(std::string_view key, std::string& out) {
    if (const auto* n = get(key)) {
      if (const auto* s = n->as_string()) {
        out = s->get();
      } else {
        bad(*n, key, "expected a string");
      }
    }
  }
  void boolean(std::string_view key, bool& out) {
    if (const auto* n = get(key)) {
      if (const auto* b = n->as_boolean()) {
        out = b->get();
      } else {
        bad(*n, key, "expected true or false");
      }
    }
  }
  void integer(std::string_view key, std::int64_t& out, std::int64_t lo, std::int64_t hi) {
    if (const auto* n = get(key)) {
      const auto* i = n->as_integer();
      if (i == nullptr || i->get() < lo || i->get() > hi) {
        bad(*n, key, fmt::format("expected an integer in [{}, {}]", lo, hi));
      } else {
        out = i->get();
      }
    }
  }
  void number(std::string_view key, double& out, double lo, double hi) {
    if (const auto* n = get(key)) {
      const auto v = n->value<double>();
      if (!v || *v < lo || *v > hi) {
        bad(*n, key, fmt::format("expected a number in [{}, {}]", lo, hi));
      } else {
        out = *v;
      }
    }
  }
  void bad(const toml::node& n, std::string_view key, std::string_view what) {
    problem_(line_of(n), fmt::format("uplink.{}", key), what);
  }
  void unknown() {
    for (auto&& [k, v] : t_) {
      if (used_.count(std::string(k.str())) == 0) {
        problem_(static_cast<int>(k.source().begin.line), fmt::format("uplink.{}", k.str()),
                 "unknown key (docs/uplink.md lists the keys of [uplink])");
      }
    }
  }

 private:
  const toml::table& t_;
  const std::function<void(int, std::string_view, std::string_view)>& problem_;
  std::set<std::string, std::less<>> used_;
};

}  // namespace

void read_uplink(const toml::node& node, std::string_view tower_id, Uplink& u,
                 const std::function<void(int, std::string_view, std::string_view)>& problem) {
  const auto* t = node.as_table();
  if (t == nullptr) {
    problem(line_of(node), "uplink", "expected a table [uplink]");
    return;
  }
  Keys k(*t, problem);
  u.enabled = true;
  u.line = line_of(node);
  k.boolean("enabled", u.enabled);
  k.text("name", u.name);
  k.text("broker_host", u.broker_host);
  k.integer("broker_port", u.broker_port, 1, 65535);
  if (const auto* n = k.get("protocol")) {
    const auto v = n->value<std::string>();
    if (v && *v == "5") {
      u.protocol = 5;
    } else if (v && *v == "3.1.1") {
      u.protocol = 4;
    } else {
      k.bad(*n, "protocol", "expected \"5\" (MQTT 5.0) or \"3.1.1\"");
    }
  }
  k.text("client_id", u.client_id);
  k.text("username", u.username);
  if (const auto* n = k.get("password")) {
    k.bad(*n, "password",
          "a password is never read from the configuration: put it in a file and name it "
          "with password_file, or use password_credential with systemd's LoadCredential=");
  }
  k.text("password_file", u.password_file);
  k.text("password_credential", u.password_credential);
  k.text("ca_file", u.ca_file);
  k.text("cert_file", u.cert_file);
  k.text("key_file", u.key_file);
  k.boolean("allow_insecure", u.allow_insecure);
  k.text("topic_prefix", u.topic_prefix);
  if (const auto* n = k.get("publish")) {
    const auto v = n->value<std::string>();
    if (v && (*v == "rollups" || *v == "samples")) {
      u.per_sample = *v == "samples";
    } else {
      k.bad(*n, "publish", "expected \"rollups\" (per-minute, the default) or \"samples\"");
    }
  }
  k.boolean("rollup_std", u.rollup_std);
  k.integer("publish_interval_s", u.publish_interval_s, 0, 86'400);
  k.integer("tower_period_s", u.tower_period_s, 60, 86'400);
  k.integer("batch_max_records", u.batch_max_records, 1, 10'000);
  k.number("backlog_rate_msgs_per_s", u.backlog_rate_msgs_per_s, 0.01, 10'000.0);
  k.integer("max_inflight", u.max_inflight, 1, 1000);
  k.integer("keepalive_s", u.keepalive_s, 5, 3600);
  k.integer("ack_timeout_s", u.ack_timeout_s, 1, 3600);
  k.integer("read_interval_ms", u.read_interval_ms, 10, 60'000);
  k.integer("settle_ms", u.settle_ms, 0, 600'000);
  k.integer("reconnect_initial_s", u.reconnect_initial_s, 1, 3600);
  k.integer("reconnect_max_s", u.reconnect_max_s, 1, 86'400);
  k.integer("auth_retry_s", u.auth_retry_s, 1, 86'400);
  k.unknown();
  if (!u.enabled) return;
  const int line = u.line;
  if (u.broker_host.empty())
    problem(line, "uplink.broker_host", "required (the broker's host name or address)");
  if (u.client_id.empty()) u.client_id = fmt::format("plumb-{}", tower_id);
  if (u.name.empty()) problem(line, "uplink.name", "must not be empty");
  if (u.topic_prefix.empty() || u.topic_prefix.find_first_of("+#") != std::string::npos ||
      u.topic_prefix.back() == '/') {
    problem(line, "uplink.topic_prefix", "expected a topic without wildcards or trailing '/'");
  }
  if (!u.tls() && !u.allow_insecure) {
    problem(line, "uplink.ca_file",
            "required: plain TCP is refused (the password and the data would cross the network "
            "in clear); give the broker's CA, or set allow_insecure = true");
  }
  if (u.cert_file.empty() != u.key_file.empty()) {
    problem(line, u.cert_file.empty() ? "uplink.cert_file" : "uplink.key_file",
            "a client certificate needs both cert_file and key_file");
  }
  if (!u.cert_file.empty() && !u.tls()) {
    problem(line, "uplink.cert_file", "a client certificate needs TLS (ca_file)");
  }
  if (!u.password_file.empty() && !u.password_credential.empty()) {
    problem(line, "uplink.password_file", "give password_file or password_credential, not both");
  }
  if ((!u.password_file.empty() || !u.password_credential.empty()) && u.username.empty()) {
    problem(line, "uplink.username", "a password needs a username");
  }
  if (u.reconnect_max_s < u.reconnect_initial_s) {
    problem(line, "uplink.reconnect_max_s", "must not be below reconnect_initial_s");
  }
}

}  // namespace plumb::config
