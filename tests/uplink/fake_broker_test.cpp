// SPDX-License-Identifier: Apache-2.0
// A broker that accepts and never acknowledges (docs/uplink.md "Memory"): a tiny TCP server
// that answers CONNECT with CONNACK and PINGREQ with PINGRESP and never sends a PUBACK. The
// uplink keeps at most its window of messages unacknowledged per connection, gives the
// connection up after ack_timeout_s, and plumbd's memory stays flat.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>

#include <atomic>
#include <mutex>
#include <thread>
#include <vector>

#include "daemon_fixture.hpp"

namespace {

using namespace plumb::testing;
using namespace std::chrono_literals;

class SilentBroker {
 public:
  SilentBroker() {
    listen_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    int one = 1;
    ::setsockopt(listen_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ::bind(listen_, reinterpret_cast<sockaddr*>(&a), sizeof a);
    socklen_t len = sizeof a;
    ::getsockname(listen_, reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
    ::listen(listen_, 8);
    thread_ = std::thread([this] { run(); });
  }
  ~SilentBroker() {
    stop_ = true;
    thread_.join();
    ::close(listen_);
  }
  [[nodiscard]] int port() const { return port_; }
  // PUBLISH packets received on each connection so far.
  std::vector<int> publishes() {
    std::lock_guard l(mu_);
    return counts_;
  }

 private:
  struct Conn {
    int fd;
    std::string buf;
    std::size_t index;
  };
  void run() {
    std::vector<Conn> conns;
    while (!stop_) {
      std::vector<pollfd> p{{listen_, POLLIN, 0}};
      for (auto& c : conns) p.push_back({c.fd, POLLIN, 0});
      if (::poll(p.data(), p.size(), 100) <= 0) continue;
      const std::size_t polled = p.size() - 1;  // a connection accepted below was not polled
      if (p[0].revents & POLLIN) {
        const int fd = ::accept4(listen_, nullptr, nullptr, SOCK_CLOEXEC);
        if (fd >= 0) {
          std::lock_guard l(mu_);
          conns.push_back({fd, {}, counts_.size()});
          counts_.push_back(0);
        }
      }
      for (std::size_t i = 0; i < polled; ++i) {
        if (!(p[i + 1].revents & (POLLIN | POLLHUP))) continue;
        char b[65536];
        const ssize_t n = ::recv(conns[i].fd, b, sizeof b, 0);
        if (n <= 0) {
          ::close(conns[i].fd);
          conns[i].fd = -1;
          continue;
        }
        conns[i].buf.append(b, static_cast<std::size_t>(n));
        parse(conns[i]);
      }
      std::erase_if(conns, [](const Conn& c) { return c.fd < 0; });
    }
    for (auto& c : conns) ::close(c.fd);
  }
  // MQTT 3.1.1 §2.2: a type byte, the remaining length (7 bits per byte), the rest.
  void parse(Conn& c) {
    for (;;) {
      if (c.buf.size() < 2) return;
      std::size_t len = 0, i = 1;
      int shift = 0;
      for (;; ++i) {
        if (i >= c.buf.size()) return;
        const auto byte = static_cast<unsigned char>(c.buf[i]);
        len |= static_cast<std::size_t>(byte & 0x7f) << shift;
        shift += 7;
        if ((byte & 0x80) == 0) break;
      }
      if (c.buf.size() < i + 1 + len) return;
      const auto type = static_cast<unsigned char>(c.buf[0]) >> 4;
      c.buf.erase(0, i + 1 + len);
      if (type == 1) {  // CONNECT -> CONNACK, session not present, accepted
        const char ack[] = {0x20, 0x02, 0x00, 0x00};
        (void)::send(c.fd, ack, sizeof ack, MSG_NOSIGNAL);
      } else if (type == 12) {  // PINGREQ -> PINGRESP
        const char resp[] = {static_cast<char>(0xd0), 0x00};
        (void)::send(c.fd, resp, sizeof resp, MSG_NOSIGNAL);
      } else if (type == 3) {  // PUBLISH: never acknowledged
        std::lock_guard l(mu_);
        ++counts_[c.index];
      }
    }
  }

  int listen_ = -1;
  int port_ = 0;
  std::atomic<bool> stop_{false};
  std::thread thread_;
  std::mutex mu_;
  std::vector<int> counts_;
};

TEST(UplinkSilentBroker, UnacknowledgedMessagesStayWithinTheWindowAndMemoryIsFlat) {
  SilentBroker broker;
  Daemon d(fmt::format(R"(
[uplink]
broker_host = "127.0.0.1"
broker_port = {}
allow_insecure = true
protocol = "3.1.1"
publish = "samples"
publish_interval_s = 0
batch_max_records = 1
max_inflight = 4
ack_timeout_s = 3
read_interval_ms = 50
settle_ms = 200
reconnect_initial_s = 1
reconnect_max_s = 1
)",
                       broker.port()));
  ASSERT_TRUE(d.ready()) << d.log();
  const auto end = std::chrono::steady_clock::now() + 4s;
  long rss_first = -1;
  std::int64_t max_in_flight = 0;
  while (std::chrono::steady_clock::now() < end || broker.publishes().size() < 3) {
    if (auto s = request(d.socket(), "status", {}, 2s); s && (*s)["ok"] == true) {
      max_in_flight = std::max<std::int64_t>(max_in_flight, (*s)["result"]["uplink"]["in_flight"]);
    }
    if (rss_first < 0 && std::chrono::steady_clock::now() > end - 2s)
      rss_first = status_kb(d.pid(), "VmRSS");
    std::this_thread::sleep_for(100ms);
    if (std::chrono::steady_clock::now() > end + 20s) break;
  }
  const auto counts = broker.publishes();
  ASSERT_GE(counts.size(), 3u) << "the ack timeout gives each connection up: " << d.log();
  // Per connection: the retained status plus the window of 4 (one message per batch here).
  for (int c : counts) EXPECT_LE(c, 1 + 4);
  EXPECT_GE(counts[0], 3);
  EXPECT_LE(max_in_flight, 4);
  const long rss_last = status_kb(d.pid(), "VmRSS");
#if defined(__SANITIZE_ADDRESS__)
  // An ASan build of plumbd keeps freed memory in its quarantine (up to 256 MiB), so its
  // RSS grows with every allocation: the bound holds for the real build only; the window
  // bounds above are what holds memory and are checked in both.
  (void)rss_first;
  (void)rss_last;
#else
  EXPECT_LT(rss_last - rss_first, 2048) << rss_first << " kB then " << rss_last << " kB";
#endif
  EXPECT_NE(d.log().find("not acknowledged within 3 s"), std::string::npos);
}

}  // namespace
