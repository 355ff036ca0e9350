// SPDX-License-Identifier: Apache-2.0
// systemd service notifications (sd_notify(3)): READY, RELOADING, STOPPING, STATUS, WATCHDOG.
//
// Outside systemd (no NOTIFY_SOCKET) every call is a cheap no-op, so plumbd runs the same
// from a shell, in tests and under the service manager.
#pragma once

#include <cstdint>
#include <string_view>

namespace plumb::daemon {

class Notifier {
 public:
  // Reads NOTIFY_SOCKET and WATCHDOG_USEC (via sd_watchdog_enabled) once.
  Notifier();

  [[nodiscard]] bool enabled() const noexcept { return enabled_; }
  // Watchdog interval requested by systemd (WatchdogSec=), 0 when none.
  [[nodiscard]] std::int64_t watchdog_interval_ns() const noexcept { return watchdog_ns_; }

  void ready() const;      // READY=1 (with the current status)
  void reloading() const;  // RELOADING=1 plus MONOTONIC_USEC (systemd >= 253 wants it)
  void stopping() const;   // STOPPING=1
  void watchdog() const;   // WATCHDOG=1
  void status(std::string_view line) const;  // STATUS=<one line>

 private:
  void send(std::string_view state) const;
  bool enabled_ = false;
  std::int64_t watchdog_ns_ = 0;
};

}  // namespace plumb::daemon
