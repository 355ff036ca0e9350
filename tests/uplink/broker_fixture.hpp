// SPDX-License-Identifier: Apache-2.0
// Test helper: the real Debian mosquitto broker on a free port with a password file
// (mosquitto_passwd) and TLS from a CA made here with openssl, and a persistent QoS 1
// subscriber (mosquitto_sub) that records every message as "topic<TAB>payload".
#pragma once

#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "process_util.hpp"

namespace plumb::testing {

inline constexpr const char* kMosquitto = "/usr/sbin/mosquitto";

inline bool have_mosquitto() { return ::access(kMosquitto, X_OK) == 0; }

inline int free_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t len = sizeof a;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  ::close(fd);
  return ntohs(a.sin_port);
}

inline bool port_open(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  const bool ok = ::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  ::close(fd);
  return ok;
}

class Broker {
 public:
  // Users "plumb" (password "gateway-secret") and "sub" (password "sub-secret"); a client
  // certificate from the same CA (client.pem, client.key) for the second listener.
  Broker() : port_(free_port()), cert_port_(free_port()) {
    while (cert_port_ == port_) cert_port_ = free_port();
    // mosquitto started as root drops to user mosquitto, which must read these files.
    ::chmod(dir_.path().c_str(), 0755);
    const auto run = [&](const std::string& cmd) {
      return std::system((cmd + " >>'" + dir_ / "setup.log" + "' 2>&1").c_str()) == 0;
    };
    ok_ = run("cd '" + dir_.path() +
              "' && openssl req -x509 -newkey rsa:2048 -nodes -days 2 "
              "-subj /CN=plumb-test-ca -keyout ca.key -out ca.pem") &&
          run("cd '" + dir_.path() +
              "' && openssl req -newkey rsa:2048 -nodes -subj /CN=localhost "
              "-keyout server.key -out server.csr") &&
          run("cd '" + dir_.path() +
              "' && printf 'subjectAltName=IP:127.0.0.1,DNS:localhost\\n' > "
              "san.ext && openssl x509 -req -in server.csr -CA ca.pem -CAkey ca.key "
              "-CAcreateserial -days 2 -extfile san.ext -out server.pem") &&
          run("cd '" + dir_.path() +
              "' && openssl req -newkey rsa:2048 -nodes -subj /CN=plumb-gateway "
              "-keyout client.key -out client.csr && openssl x509 -req -in client.csr -CA "
              "ca.pem -CAkey ca.key -CAcreateserial -days 2 -out client.pem") &&
          run("mosquitto_passwd -c -b '" + dir_ / "passwd" + "' plumb gateway-secret") &&
          run("mosquitto_passwd -b '" + dir_ / "passwd" + "' sub sub-secret") &&
          run("chmod 0644 '" + dir_ / "passwd" + "' '" + dir_ / "server.key" + "'");
    std::filesystem::create_directories(dir_ / "persist");
    ::chmod((dir_ / "persist").c_str(), 0777);
    std::ofstream(dir_ / "mosquitto.conf")
        << "per_listener_settings false\nallow_anonymous false\npassword_file " << dir_ / "passwd"
        << "\npersistence true\npersistence_location " << dir_ / "persist/"
        << "\nautosave_interval 1\nlog_dest stderr\nlog_type all\nmax_queued_messages 100000\n"
        << "listener " << port_ << " 127.0.0.1\ncafile " << dir_ / "ca.pem"
        << "\ncertfile " << dir_ / "server.pem"
        << "\nkeyfile "
        << dir_ / "server.key"
        // A second listener that takes only clients with a certificate from the CA.
        << "\nlistener " << cert_port_ << " 127.0.0.1\ncafile " << dir_ / "ca.pem"
        << "\ncertfile " << dir_ / "server.pem"
        << "\nkeyfile " << dir_ / "server.key"
        << "\nrequire_certificate true\n";
    std::ofstream(dir_ / "gateway.pw") << "gateway-secret\n";
    std::ofstream(dir_ / "wrong.pw") << "not-the-password\n";
  }
  ~Broker() {
    stop_subscriber();
    stop();
  }
  [[nodiscard]] bool ok() const { return ok_; }
  [[nodiscard]] int port() const { return port_; }
  // The listener that requires a client certificate (client.pem and client.key in path()).
  [[nodiscard]] int cert_port() const { return cert_port_; }
  [[nodiscard]] std::string ca() const { return dir_ / "ca.pem"; }
  [[nodiscard]] std::string path(const std::string& name) const { return dir_ / name; }
  // mosquitto_sub on the plain listener as user "sub" at QoS 1, line-buffered (stdbuf), with
  // client id `id`, topic filter `filter` and output format `format` (its -F); `persistent`
  // adds -c (the broker keeps the session and queues for it while it is away).
  [[nodiscard]] std::vector<std::string> subscriber_argv(const std::string& id,
                                                         const std::string& filter,
                                                         const std::string& format,
                                                         bool persistent = false) const {
    std::vector<std::string> argv{"/usr/bin/stdbuf",
                                  "-oL",
                                  "/usr/bin/mosquitto_sub",
                                  "-h",
                                  "127.0.0.1",
                                  "-p",
                                  std::to_string(port_),
                                  "--cafile",
                                  ca(),
                                  "-u",
                                  "sub",
                                  "-P",
                                  "sub-secret",
                                  "-q",
                                  "1"};
    if (persistent) argv.emplace_back("-c");
    for (const std::string& w :
         {std::string("-i"), id, std::string("-t"), filter, std::string("-F"), format})
      argv.push_back(w);
    return argv;
  }
  [[nodiscard]] std::string log() const { return read_file(dir_ / "broker.err"); }

  bool start() {
    ++starts_;
    broker_ = std::make_unique<Child>(
        std::vector<std::string>{kMosquitto, "-c", dir_ / "mosquitto.conf"},
        std::map<std::string, std::string>{}, dir_ / "broker.out",
        dir_ / ("broker.err" + std::string(starts_ > 1 ? "." + std::to_string(starts_) : "")));
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (std::chrono::steady_clock::now() < end) {
      if (port_open(port_) && port_open(cert_port_)) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return false;
  }
  void stop() {
    if (!broker_) return;
    broker_->signal(SIGTERM);  // saves the subscriber's session and its queued messages
    (void)broker_->wait(std::chrono::seconds(10));
    broker_.reset();
  }
  // A persistent session (-c, a fixed id) at QoS 1: messages published while it reconnects
  // after a broker restart are queued for it.
  void start_subscriber(const std::string& filter = "plumb/v1/#") {
    sub_ = std::make_unique<Child>(subscriber_argv("plumb-test-sub", filter, "%t\t%p", true),
                                   std::map<std::string, std::string>{}, dir_ / "received.txt",
                                   dir_ / "sub.err");
  }
  void stop_subscriber() {
    if (!sub_) return;
    sub_->signal(SIGTERM);
    (void)sub_->wait(std::chrono::seconds(5));
    sub_.reset();
  }
  [[nodiscard]] std::string received_path() const { return dir_ / "received.txt"; }
  // (topic, payload) of every message received so far.
  [[nodiscard]] std::vector<std::pair<std::string, nlohmann::json>> received() const {
    std::vector<std::pair<std::string, nlohmann::json>> out;
    std::ifstream in(received_path());
    std::string line;
    while (std::getline(in, line)) {
      const auto tab = line.find('\t');
      if (tab == std::string::npos) continue;
      auto j = nlohmann::json::parse(line.substr(tab + 1), nullptr, false);
      if (!j.is_discarded()) out.emplace_back(line.substr(0, tab), std::move(j));
    }
    return out;
  }

 private:
  TempDir dir_;
  int port_;
  int cert_port_;
  bool ok_ = false;
  int starts_ = 0;
  std::unique_ptr<Child> broker_;
  std::unique_ptr<Child> sub_;
};

}  // namespace plumb::testing
