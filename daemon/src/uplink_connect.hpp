// SPDX-License-Identifier: Apache-2.0
// The start of an uplink connection off the main loop (docs/uplink.md "Reconnecting"):
// MqttSession::connect() resolves the broker's host name with a blocking getaddrinfo inside
// libmosquitto (mosquitto_connect_async resolves too), which can take tens of seconds on a
// site whose DNS is down. A ConnectJob runs that one call on a short-lived thread of its own
// and reports through an eventfd in the uplink's epoll set, so the main loop keeps answering
// the socket and polling meanwhile. While the job runs the main loop does not touch the
// session (the job holds it); libmosquitto calls no callback from its connect path
// (lib/connect.c, mosquitto__reconnect), so nothing runs on the job's thread but the connect.
// Private to plumb::daemon.
#pragma once

#include <memory>
#include <mutex>

#include "plumb/result.hpp"
#include "plumb/uplink/session.hpp"

namespace plumb::daemon {

class ConnectJob {
 public:
  // Starts session->connect() on a new thread; nullptr (and the reason) when no thread or
  // eventfd can be had.
  static Result<std::unique_ptr<ConnectJob>> start(std::unique_ptr<uplink::MqttSession> session);
  // A job not finished when destroyed is abandoned: its thread goes on (it cannot be
  // interrupted inside getaddrinfo) and destroys the session when connect() returns.
  ~ConnectJob();
  ConnectJob(const ConnectJob&) = delete;
  ConnectJob& operator=(const ConnectJob&) = delete;

  // Readable (EPOLLIN) once connect() returned.
  [[nodiscard]] int fd() const;
  // After fd() became readable: connect()'s outcome, and the session back (nullptr when the
  // outcome is an error or take() was called before).
  std::unique_ptr<uplink::MqttSession> take(Status* outcome);

  struct Shared;

 private:
  explicit ConnectJob(std::shared_ptr<Shared> shared);
  std::shared_ptr<Shared> shared_;
};

}  // namespace plumb::daemon
