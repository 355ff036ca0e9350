// SPDX-License-Identifier: Apache-2.0
// ConnectJob (uplink_connect.hpp): MqttSession::connect() on a short-lived thread.
#include "uplink_connect.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <system_error>
#include <thread>

namespace plumb::daemon {

// Shared by the job and its thread; the last of the two to let go closes the eventfd, so
// the thread never writes to a closed (or reused) descriptor.
struct ConnectJob::Shared {
  std::mutex mu;
  std::unique_ptr<uplink::MqttSession> session;  // the thread's until done
  bool done = false;
  bool abandoned = false;
  Status outcome;
  int efd = -1;
  ~Shared() {
    if (efd >= 0) ::close(efd);
  }
};

ConnectJob::ConnectJob(std::shared_ptr<Shared> shared) : shared_(std::move(shared)) {}

Result<std::unique_ptr<ConnectJob>> ConnectJob::start(
    std::unique_ptr<uplink::MqttSession> session) {
  auto shared = std::make_shared<Shared>();
  shared->efd = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
  if (shared->efd < 0) {
    return fail(Errc::io_error, fmt::format("eventfd: {}", std::strerror(errno)));
  }
  uplink::MqttSession* s = session.get();
  shared->session = std::move(session);
  try {
    std::thread([shared, s] {
      Status st = s->connect();  // blocking inside getaddrinfo; nothing else touches s
      std::unique_ptr<uplink::MqttSession> drop;
      {
        std::lock_guard lk(shared->mu);
        shared->outcome = std::move(st);
        shared->done = true;
        if (shared->abandoned) drop = std::move(shared->session);
      }
      drop.reset();  // abandoned: nobody will take it
      const std::uint64_t one = 1;
      if (::write(shared->efd, &one, sizeof one) != sizeof one) {
        spdlog::debug("uplink: connect job: eventfd write: {}", std::strerror(errno));
      }
    }).detach();
  } catch (const std::system_error& e) {
    return fail(Errc::io_error, fmt::format("cannot start the connect thread: {}", e.what()));
  }
  return std::unique_ptr<ConnectJob>(new ConnectJob(std::move(shared)));
}

ConnectJob::~ConnectJob() {
  std::unique_ptr<uplink::MqttSession> drop;
  std::lock_guard lk(shared_->mu);
  if (shared_->done) {
    drop = std::move(shared_->session);  // finished, never taken
  } else {
    shared_->abandoned = true;
  }
}

int ConnectJob::fd() const { return shared_->efd; }

std::unique_ptr<uplink::MqttSession> ConnectJob::take(Status* outcome) {
  std::lock_guard lk(shared_->mu);
  if (!shared_->done) {
    *outcome = fail(Errc::internal, "the connect job has not finished");
    return nullptr;
  }
  std::uint64_t n = 0;
  (void)::read(shared_->efd, &n, sizeof n);
  *outcome = shared_->outcome;
  if (!shared_->outcome) {
    shared_->session.reset();
    return nullptr;
  }
  return std::move(shared_->session);
}

}  // namespace plumb::daemon
