// SPDX-License-Identifier: Apache-2.0
// The uplink's state as the socket's status reply shows it (docs/protocol.md "status",
// docs/uplink.md "Status"): written by the uplink on the main thread, read by the status
// handler (also the main thread today; the lock keeps it safe if that moves).
#pragma once

#include <cstdint>
#include <mutex>
#include <string>

namespace plumb::daemon {

struct UplinkStatus {
  // disabled, connecting, connected, backoff, auth_failed, stopped
  std::string state = "disabled";
  std::string broker;                // "host:port (MQTT 5, TLS)"
  std::int64_t cursor_utc_ns = 0;    // samples stream: acknowledged up to here (0: nothing yet)
  std::int64_t backlog_samples = 0;  // stored samples after the cursor (counted, bounded)
  std::uint64_t sent = 0;            // messages published (this run)
  std::uint64_t acked = 0;           // of those, acknowledged (PUBACK)
  std::uint64_t in_flight = 0;
  std::uint64_t connects = 0;  // accepted connections (this run)
  std::string last_error;
  std::int64_t next_attempt_utc_ns = 0;  // backoff / auth_failed: the next connection attempt
};

class UplinkStatusBoard {
 public:
  void set(UplinkStatus s) {
    std::lock_guard lock(mu_);
    s_ = std::move(s);
  }
  [[nodiscard]] UplinkStatus get() const {
    std::lock_guard lock(mu_);
    return s_;
  }

 private:
  mutable std::mutex mu_;
  UplinkStatus s_;
};

}  // namespace plumb::daemon
