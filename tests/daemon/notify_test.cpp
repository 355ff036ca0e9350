// SPDX-License-Identifier: Apache-2.0
// Tests of the sd_notify wrapper against the test's own NOTIFY_SOCKET.
#include "plumb/daemon/notify.hpp"

#include <gtest/gtest.h>
#include <stdlib.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <string>

namespace {

class NotifySocket {
 public:
  NotifySocket() {
    path_ = "/tmp/plumb-notify-" + std::to_string(getpid()) + ".sock";
    unlink(path_.c_str());
    fd_ = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    path_.copy(addr.sun_path, sizeof(addr.sun_path) - 1);
    EXPECT_EQ(bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)), 0);
    timeval tv{2, 0};
    setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
  }
  ~NotifySocket() {
    close(fd_);
    unlink(path_.c_str());
  }
  [[nodiscard]] const std::string& path() const { return path_; }
  std::string receive() const {
    char buf[4096];
    const ssize_t n = recv(fd_, buf, sizeof(buf), 0);
    return n > 0 ? std::string(buf, static_cast<std::size_t>(n)) : std::string("<timeout>");
  }

 private:
  std::string path_;
  int fd_ = -1;
};

TEST(Notifier, SendsEveryStateToNotifySocket) {
  NotifySocket sock;
  setenv("NOTIFY_SOCKET", sock.path().c_str(), 1);
  setenv("WATCHDOG_USEC", "3000000", 1);
  setenv("WATCHDOG_PID", std::to_string(getpid()).c_str(), 1);
  plumb::daemon::Notifier n;
  EXPECT_TRUE(n.enabled());
  EXPECT_EQ(n.watchdog_interval_ns(), 3'000'000'000);

  n.ready();
  EXPECT_EQ(sock.receive(), "READY=1");
  n.status("4 sensors: 3 ok,\n1 faulted");
  EXPECT_EQ(sock.receive(), "STATUS=4 sensors: 3 ok, 1 faulted");
  n.watchdog();
  EXPECT_EQ(sock.receive(), "WATCHDOG=1");
  n.reloading();
  EXPECT_EQ(sock.receive().rfind("RELOADING=1\nMONOTONIC_USEC=", 0), 0u);
  n.stopping();
  EXPECT_EQ(sock.receive(), "STOPPING=1");
  unsetenv("NOTIFY_SOCKET");
  unsetenv("WATCHDOG_USEC");
  unsetenv("WATCHDOG_PID");
}

TEST(Notifier, DisabledOutsideSystemd) {
  unsetenv("NOTIFY_SOCKET");
  unsetenv("WATCHDOG_USEC");
  plumb::daemon::Notifier n;
  EXPECT_FALSE(n.enabled());
  EXPECT_EQ(n.watchdog_interval_ns(), 0);
  n.ready();  // a no-op, must not fail
}

}  // namespace
