// SPDX-License-Identifier: Apache-2.0
// One connection to an MQTT broker through libmosquitto, driven by the caller's event loop
// (docs/uplink.md "Client"): no thread of libmosquitto's own. The caller watches fd() for
// reading, and for writing while want_write(), and calls on_readable(), on_writable() and,
// about once a second, misc() (keep-alive). Callbacks run inside those calls.
// One session is one connection attempt: after a failure or a loss it is destroyed and the
// next attempt makes a new one, so nothing libmosquitto queued survives into it (the uplink
// sends again from its cursor).
#pragma once

#include <functional>
#include <memory>
#include <string>

#include "plumb/result.hpp"

struct mosquitto;

namespace plumb::uplink {

struct SessionOptions {
  std::string host;
  int port = 8883;
  int protocol = 5;  // 5: MQTT 5.0, 4: MQTT 3.1.1
  std::string client_id;
  bool clean_session = true;
  std::string username;  // empty: none
  std::string password;  // read from its file by the caller
  std::string ca_file;   // empty: plain TCP
  std::string cert_file, key_file;
  int keepalive_s = 120;
  int max_inflight = 16;
  std::string will_topic;  // empty: no last will
  std::string will_payload;
};

struct SessionCallbacks {
  // CONNACK: rc 0 accepted; else the MQTT 3.1.1 return code or MQTT 5 reason code.
  std::function<void(int rc)> on_connect;
  // The connection ended (rc 0: asked for by disconnect()).
  std::function<void(int rc)> on_disconnect;
  // A QoS 1 message was acknowledged (PUBACK), reason code 0 unless MQTT 5 said otherwise.
  std::function<void(int mid, int reason)> on_publish;
};

// The CONNACK codes that mean "credentials refused": 3.1.1 return codes 4 and 5; MQTT 5
// reason codes 0x86 (bad user name or password) and 0x87 (not authorized).
bool is_auth_refusal(int protocol, int rc) noexcept;
// Text of a CONNACK code or a libmosquitto error.
std::string connack_text(int protocol, int rc);
std::string mosquitto_error_text(int err);

class MqttSession {
 public:
  static Result<std::unique_ptr<MqttSession>> open(const SessionOptions& options,
                                                   SessionCallbacks callbacks);
  ~MqttSession();
  MqttSession(const MqttSession&) = delete;
  MqttSession& operator=(const MqttSession&) = delete;

  // Starts the TCP connection (non-blocking; a host name is resolved here, blocking).
  Status connect();
  [[nodiscard]] int fd() const;
  [[nodiscard]] bool want_write() const;
  // libmosquitto result codes (MOSQ_ERR_SUCCESS = 0); non-zero: the connection is gone.
  int on_readable();
  int on_writable();
  int misc();
  // QoS 1; returns the message id.
  Result<int> publish(const std::string& topic, const std::string& payload, bool retain);
  void disconnect();

 private:
  explicit MqttSession(SessionOptions options, SessionCallbacks callbacks);
  SessionOptions opt_;
  SessionCallbacks cb_;
  mosquitto* m_ = nullptr;
};

}  // namespace plumb::uplink
