// SPDX-License-Identifier: Apache-2.0
// systemd service notifications through libsystemd's sd_notify (see notify.hpp).
#include "plumb/daemon/notify.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <systemd/sd-daemon.h>

#include <cstdlib>
#include <string>

#include "plumb/time.hpp"

namespace plumb::daemon {

Notifier::Notifier() {
  const char* sock = std::getenv("NOTIFY_SOCKET");
  enabled_ = sock != nullptr && *sock != '\0';
  std::uint64_t usec = 0;
  // sd_watchdog_enabled(3): > 0 when WATCHDOG_USEC is set for this process.
  if (sd_watchdog_enabled(0, &usec) > 0) watchdog_ns_ = static_cast<std::int64_t>(usec) * 1000;
}

void Notifier::send(std::string_view state) const {
  if (!enabled_) return;
  const std::string s(state);
  const int r = sd_notify(0, s.c_str());
  if (r < 0) spdlog::warn("sd_notify({}) failed: {}", s.substr(0, s.find('\n')), -r);
}

void Notifier::ready() const { send("READY=1"); }

void Notifier::reloading() const {
  // systemd.service(5), Type=notify-reload: RELOADING=1 with MONOTONIC_USEC of CLOCK_MONOTONIC.
  send(fmt::format("RELOADING=1\nMONOTONIC_USEC={}", monotonic_ns() / 1000));
}

void Notifier::stopping() const { send("STOPPING=1"); }
void Notifier::watchdog() const { send("WATCHDOG=1"); }

void Notifier::status(std::string_view line) const {
  std::string clean(line);
  for (char& c : clean) {
    if (c == '\n') c = ' ';
  }
  send("STATUS=" + clean);
}

}  // namespace plumb::daemon
