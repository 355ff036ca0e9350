// SPDX-License-Identifier: Apache-2.0
// The MQTT uplink in plumbd's main loop (docs/uplink.md): one epoll fd that the loop watches
// (the uplink's timer and its broker socket are inside it) and service() after every
// wake-up. Without an [uplink] section it holds nothing and never becomes ready: no thread,
// no timer, no socket.
#pragma once

#include <memory>
#include <string>

namespace plumb::daemon {

class Runtime;
class UplinkService;

class UplinkHost {
 public:
  explicit UplinkHost(Runtime& runtime);
  ~UplinkHost();
  UplinkHost(const UplinkHost&) = delete;
  UplinkHost& operator=(const UplinkHost&) = delete;

  [[nodiscard]] int fd() const noexcept { return ep_; }
  void service();
  // After a reload: a changed [uplink] (or storage path, tower) restarts the uplink.
  void reconfigure();
  // Orderly stop: "offline" published, cursors stored (before the writer stops).
  void stop();

 private:
  void start();
  Runtime& runtime_;
  int ep_ = -1;
  std::unique_ptr<UplinkService> service_;
  std::string fingerprint_;
};

}  // namespace plumb::daemon
