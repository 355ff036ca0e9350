// SPDX-License-Identifier: Apache-2.0
// MqttSession (session.hpp): the libmosquitto calls, nothing else.
#include "plumb/uplink/session.hpp"

#include <fmt/format.h>
#include <mosquitto.h>
#include <mqtt_protocol.h>
#include <spdlog/spdlog.h>

#include <cerrno>
#include <cstring>
#include <mutex>

namespace plumb::uplink {
namespace {

void init_library() {
  static std::once_flag once;
  std::call_once(once, [] { mosquitto_lib_init(); });
}

MqttSession* self(void* obj) { return static_cast<MqttSession*>(obj); }

}  // namespace

bool is_auth_refusal(int protocol, int rc) noexcept {
  if (protocol == 5) return rc == MQTT_RC_BAD_USERNAME_OR_PASSWORD || rc == MQTT_RC_NOT_AUTHORIZED;
  return rc == CONNACK_REFUSED_BAD_USERNAME_PASSWORD || rc == CONNACK_REFUSED_NOT_AUTHORIZED;
}

std::string connack_text(int protocol, int rc) {
  return protocol == 5 ? fmt::format("{} (reason code 0x{:02x})", mosquitto_reason_string(rc), rc)
                       : fmt::format("{} (return code {})", mosquitto_connack_string(rc), rc);
}

std::string mosquitto_error_text(int err) {
  if (err == MOSQ_ERR_ERRNO) return fmt::format("{} (errno)", std::strerror(errno));
  return mosquitto_strerror(err);
}

MqttSession::MqttSession(SessionOptions options, SessionCallbacks callbacks)
    : opt_(std::move(options)), cb_(std::move(callbacks)) {}

MqttSession::~MqttSession() {
  if (m_ != nullptr) mosquitto_destroy(m_);
}

Result<std::unique_ptr<MqttSession>> MqttSession::open(const SessionOptions& options,
                                                       SessionCallbacks callbacks) {
  init_library();
  std::unique_ptr<MqttSession> s(new MqttSession(options, std::move(callbacks)));
  s->m_ = mosquitto_new(options.client_id.c_str(), options.clean_session, s.get());
  if (s->m_ == nullptr) return fail(Errc::internal, "mosquitto_new failed");
  auto* m = s->m_;
  const auto check = [&](int rc, const char* what) -> Status {
    if (rc == MOSQ_ERR_SUCCESS) return {};
    return fail(Errc::invalid_argument, fmt::format("{}: {}", what, mosquitto_error_text(rc)));
  };
  if (auto st =
          check(mosquitto_int_option(m, MOSQ_OPT_PROTOCOL_VERSION,
                                     options.protocol == 5 ? MQTT_PROTOCOL_V5 : MQTT_PROTOCOL_V311),
                "protocol version");
      !st)
    return unexpected(std::move(st).error());
  // The window of messages published and not acknowledged; the uplink never hands over more
  // (so libmosquitto queues nothing beyond it), docs/uplink.md "Memory".
  if (auto st =
          check(mosquitto_max_inflight_messages_set(m, static_cast<unsigned>(options.max_inflight)),
                "max in-flight");
      !st)
    return unexpected(std::move(st).error());
  if (!options.username.empty()) {
    if (auto st = check(mosquitto_username_pw_set(
                            m, options.username.c_str(),
                            options.password.empty() ? nullptr : options.password.c_str()),
                        "username");
        !st)
      return unexpected(std::move(st).error());
  }
  if (!options.ca_file.empty()) {
    if (auto st = check(mosquitto_tls_set(
                            m, options.ca_file.c_str(), nullptr,
                            options.cert_file.empty() ? nullptr : options.cert_file.c_str(),
                            options.key_file.empty() ? nullptr : options.key_file.c_str(), nullptr),
                        "TLS (ca_file, cert_file, key_file)");
        !st)
      return unexpected(std::move(st).error());
  }
  if (!options.will_topic.empty()) {
    if (auto st = check(mosquitto_will_set(m, options.will_topic.c_str(),
                                           static_cast<int>(options.will_payload.size()),
                                           options.will_payload.data(), 1, true),
                        "last will");
        !st)
      return unexpected(std::move(st).error());
  }
  mosquitto_connect_v5_callback_set(
      m, [](mosquitto*, void* obj, int rc, int, const mosquitto_property*) {
        if (self(obj)->cb_.on_connect) self(obj)->cb_.on_connect(rc);
      });
  mosquitto_disconnect_v5_callback_set(
      m, [](mosquitto*, void* obj, int rc, const mosquitto_property*) {
        if (self(obj)->cb_.on_disconnect) self(obj)->cb_.on_disconnect(rc);
      });
  mosquitto_publish_v5_callback_set(
      m, [](mosquitto*, void* obj, int mid, int reason, const mosquitto_property*) {
        if (self(obj)->cb_.on_publish) self(obj)->cb_.on_publish(mid, reason);
      });
  mosquitto_log_callback_set(m, [](mosquitto*, void*, int level, const char* text) {
    if (level == MOSQ_LOG_ERR || level == MOSQ_LOG_WARNING) {
      spdlog::debug("libmosquitto: {}", text);
    } else {
      spdlog::trace("libmosquitto: {}", text);
    }
  });
  return s;
}

Status MqttSession::connect() {
  const int rc = mosquitto_connect_async(m_, opt_.host.c_str(), opt_.port, opt_.keepalive_s);
  if (rc != MOSQ_ERR_SUCCESS) {
    return fail(Errc::io_error, fmt::format("connect to {}:{}: {}", opt_.host, opt_.port,
                                            mosquitto_error_text(rc)));
  }
  return {};
}

int MqttSession::fd() const { return mosquitto_socket(m_); }
bool MqttSession::want_write() const { return mosquitto_want_write(m_); }
int MqttSession::on_readable() { return mosquitto_loop_read(m_, 1); }
int MqttSession::on_writable() { return mosquitto_loop_write(m_, 1); }
int MqttSession::misc() { return mosquitto_loop_misc(m_); }

Result<int> MqttSession::publish(const std::string& topic, const std::string& payload,
                                 bool retain) {
  int mid = 0;
  const int rc = mosquitto_publish(m_, &mid, topic.c_str(), static_cast<int>(payload.size()),
                                   payload.data(), 1, retain);
  if (rc != MOSQ_ERR_SUCCESS) {
    return fail(Errc::io_error, fmt::format("publish {}: {}", topic, mosquitto_error_text(rc)));
  }
  return mid;
}

void MqttSession::disconnect() { (void)mosquitto_disconnect(m_); }

}  // namespace plumb::uplink
