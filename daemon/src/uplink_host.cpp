// SPDX-License-Identifier: Apache-2.0
// UplinkHost (uplink_host.hpp): creates the uplink from the configuration, hands it the
// writer for its cursors and events, restarts it when a reload changes it.
#include "plumb/daemon/uplink_host.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <sys/epoll.h>
#include <unistd.h>

#include "plumb/daemon/runtime.hpp"
#include "uplink_service.hpp"

namespace plumb::daemon {
namespace {

// Everything the uplink is built from: a reload that changes none of it keeps the connection.
std::string fingerprint(const config::Config& c) {
  const auto& u = c.uplink;
  return fmt::format(
      "{}|{}|{}|{}|{}|{}|{}|{}|{}|{}|{}|{}|{}|{}|{}|{}|{}|{}|{}|{}|{}|{}|{}|{}|{}|{}|{}|{}|{}|{}|{"
      "}",
      u.enabled, u.name, u.broker_host, u.broker_port, u.protocol, u.client_id, u.username,
      u.password_file, u.password_credential, u.ca_file, u.cert_file, u.key_file, u.allow_insecure,
      u.topic_prefix, u.per_sample, u.rollup_std, u.publish_interval_s, u.tower_period_s,
      u.batch_max_records, u.backlog_rate_msgs_per_s, u.max_inflight, u.keepalive_s,
      u.ack_timeout_s, u.read_interval_ms, u.settle_ms, u.reconnect_initial_s, u.reconnect_max_s,
      u.auth_retry_s, c.storage.path, c.tower.id, c.sensors.size());
}

}  // namespace

UplinkHost::UplinkHost(Runtime& runtime) : runtime_(runtime), ep_(epoll_create1(EPOLL_CLOEXEC)) {
  start();
}

UplinkHost::~UplinkHost() {
  stop();
  if (ep_ >= 0) close(ep_);
}

void UplinkHost::start() {
  const auto& cfg = runtime_.config();
  fingerprint_ = fingerprint(cfg);
  if (!cfg.uplink.enabled || ep_ < 0) return;
  UplinkHooks hooks;
  hooks.event = [this](storage::Event e) {
    runtime_.with_writer([&](storage::Writer& w) { w.enqueue(std::move(e)); });
  };
  hooks.cursor = [this](storage::UplinkCursor c) {
    runtime_.with_writer([&](storage::Writer& w) { w.enqueue(std::move(c)); });
  };
  service_ = std::make_unique<UplinkService>(cfg, ep_, std::move(hooks), runtime_.uplink_status());
}

void UplinkHost::service() {
  if (service_) service_->service();
}

void UplinkHost::reconfigure() {
  if (fingerprint(runtime_.config()) == fingerprint_) return;
  spdlog::info("uplink: configuration changed; reconnecting with the new settings");
  stop();
  start();
}

void UplinkHost::stop() {
  if (!service_) return;
  service_->stop();
  service_.reset();
  runtime_.uplink_status().set({});
}

}  // namespace plumb::daemon
