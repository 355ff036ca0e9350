// SPDX-License-Identifier: Apache-2.0
// The [uplink] section: the MQTT uplink to a broker (docs/uplink.md "Configuration").
// Absent section: no uplink, no network.
#pragma once

#include <cstdint>
#include <string>

namespace plumb::config {

struct Uplink {
  bool enabled = false;          // true when the section is present (enabled = false turns it off)
  std::string name = "default";  // the cursor's name in the database (uplink_cursors)
  std::string broker_host;
  std::int64_t broker_port = 0;  // 0: 8883 with TLS, 1883 without
  int protocol = 5;              // 5 (MQTT 5.0) or 4 (MQTT 3.1.1): protocol = "5" / "3.1.1"
  std::string client_id;         // empty: "plumb-<tower id>"
  std::string username;
  // The password is never in this file: password_file names a file, password_credential a
  // systemd credential ($CREDENTIALS_DIRECTORY/<name>, LoadCredential=). Read at each connect.
  std::string password_file;
  std::string password_credential;
  std::string ca_file;    // TLS: the CA that signed the broker's certificate
  std::string cert_file;  // optional client certificate and key (both or neither)
  std::string key_file;
  bool allow_insecure = false;  // plain TCP (no ca_file) is refused unless true
  std::string topic_prefix = "plumb/v1";
  bool per_sample = false;  // publish = "samples" (else "rollups", per-minute)
  bool rollup_std = false;  // rollups also carry the standard deviations (more bytes)
  // Live data goes out in batches this often (0: at once); 30 min keeps 8 sensors at the
  // defaults well under 50 MB a month on the wire (docs/uplink.md §8).
  std::int64_t publish_interval_s = 1800;
  std::int64_t tower_period_s = 600;     // one stored tower instant per this period
  std::int64_t batch_max_records = 600;  // records in one message at most
  double backlog_rate_msgs_per_s = 5.0;  // cap of the backlog after an outage
  std::int64_t max_inflight = 16;        // messages published and not acknowledged
  std::int64_t keepalive_s = 120;
  std::int64_t ack_timeout_s = 60;       // an unacknowledged message this old: reconnect
  std::int64_t read_interval_ms = 1000;  // how often the database is read for new rows
  std::int64_t settle_ms = 5000;         // rows this much older than the newest are complete
  std::int64_t reconnect_initial_s = 1;
  std::int64_t reconnect_max_s = 300;
  std::int64_t auth_retry_s = 60;  // first retry after refused credentials
  int line = 0;                    // line of the [uplink] header, for messages

  [[nodiscard]] bool tls() const { return !ca_file.empty(); }
  [[nodiscard]] std::int64_t port() const {
    return broker_port != 0 ? broker_port : (tls() ? 8883 : 1883);
  }
};

}  // namespace plumb::config
