// SPDX-License-Identifier: Apache-2.0
// The uplink's connection (uplink_service.hpp): attempts, back-off, callbacks, socket watch.
#include "uplink_service.hpp"

#include <fmt/format.h>
#include <poll.h>
#include <spdlog/spdlog.h>
#include <sys/epoll.h>
#include <sys/socket.h>
#include <sys/timerfd.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <sstream>

#include "plumb/time.hpp"
#include "plumb/version.hpp"
#include "uplink_settings.hpp"

namespace plumb::daemon {
namespace {

// A connection that is neither accepted nor refused this long (a black-holed address, a TLS
// handshake that stalls) is given up and retried (docs/uplink.md "Reconnecting").
constexpr std::int64_t kConnectTimeoutNs = 30 * kNsPerS;

}  // namespace

UplinkService::UplinkService(const config::Config& cfg, int epoll_fd, UplinkHooks hooks,
                             UplinkStatusBoard& board)
    : cfg_(cfg.uplink),
      tower_id_(cfg.tower.id),
      sensors_(std::max<std::size_t>(1, cfg.sensors.size())),
      db_path_(cfg.storage.path),
      ep_(epoll_fd),
      hooks_(std::move(hooks)),
      board_(board),
      topics_(cfg.uplink.topic_prefix, cfg.tower.id),
      backoff_(backoff_options(cfg.uplink)),
      backlog_rate_(cfg.uplink.backlog_rate_msgs_per_s,
                    std::max(1.0, cfg.uplink.backlog_rate_msgs_per_s)) {
  tower_base_ = cfg.tower.base == config::TowerBase::rotating ? "rotating" : "fixed";
  status_.broker = broker_text();
  timer_fd_ = timerfd_create(CLOCK_MONOTONIC, TFD_CLOEXEC | TFD_NONBLOCK);
  const std::int64_t period_ns = cfg_.read_interval_ms * kNsPerMs;
  const timespec ts{static_cast<time_t>(period_ns / kNsPerS),
                    static_cast<long>(period_ns % kNsPerS)};
  const itimerspec its{ts, ts};
  timerfd_settime(timer_fd_, 0, &its, nullptr);
  epoll_event ev{};
  ev.events = EPOLLIN;
  ev.data.fd = timer_fd_;
  epoll_ctl(ep_, EPOLL_CTL_ADD, timer_fd_, &ev);
  load_cursors();
  spdlog::info("uplink {}: to {}, topics {}/{}/..., publishing {}", cfg_.name, status_.broker,
               cfg_.topic_prefix, uplink::topic_level(tower_id_),
               cfg_.per_sample ? "samples" : "per-minute rollups");
  attempt();
}

UplinkService::~UplinkService() {
  stop();
  if (timer_fd_ >= 0) {
    epoll_ctl(ep_, EPOLL_CTL_DEL, timer_fd_, nullptr);
    close(timer_fd_);
  }
}

std::string UplinkService::broker_text() const {
  return fmt::format("{}:{} (MQTT {}, {})", cfg_.broker_host, cfg_.port(),
                     cfg_.protocol == 5 ? "5" : "3.1.1", cfg_.tls() ? "TLS" : "plain TCP");
}

const char* UplinkService::state_text() const {
  switch (state_) {
    case State::connecting:
      return "connecting";
    case State::connected:
      return "connected";
    case State::backoff:
      return "backoff";
    case State::auth_failed:
      return "auth_failed";
    case State::stopped:
      return "stopped";
  }
  return "stopped";
}

void UplinkService::attempt() {
  if (state_ == State::stopped) return;
  connack_rc_.reset();
  disconnect_rc_.reset();
  auto password = read_password(cfg_);
  if (!password) {
    fail(uplink::Failure::network, password.error().message);
    return;
  }
  uplink::SessionOptions o;
  o.host = cfg_.broker_host;
  o.port = static_cast<int>(cfg_.port());
  o.protocol = cfg_.protocol;
  o.client_id = cfg_.client_id;
  o.username = cfg_.username;
  o.password = *password;
  o.ca_file = cfg_.ca_file;
  o.cert_file = cfg_.cert_file;
  o.key_file = cfg_.key_file;
  o.keepalive_s = static_cast<int>(cfg_.keepalive_s);
  o.max_inflight = static_cast<int>(cfg_.max_inflight + sensors_ + 2);
  o.will_topic = topics_.status();
  o.will_payload =
      uplink::status_payload(tower_id_, "offline", "connection lost", std::nullopt, "");
  uplink::SessionCallbacks cb;
  cb.on_connect = [this](int rc) { connack_rc_ = rc; };
  cb.on_disconnect = [this](int rc) { disconnect_rc_ = rc; };
  cb.on_publish = [this](int mid, int reason) {
    const auto it = in_flight_.find(mid);
    if (it == in_flight_.end()) return;  // the status, or a message of an earlier session
    if (reason >= 0x80) {
      // MQTT 5: the broker did not take the message (not authorised, quota): not acknowledged.
      error_ =
          fmt::format("the broker refused message {} (PUBACK reason code 0x{:02x})", mid, reason);
      disconnect_rc_ = -1;
      return;
    }
    trackers_[it->second.stream].acked(it->second.batch);
    ++status_.acked;
    in_flight_.erase(it);
  };
  auto s = uplink::MqttSession::open(o, std::move(cb));
  if (!s) {
    fail(uplink::Failure::network, s.error().message);
    return;
  }
  state_ = State::connecting;
  connect_started_mono_ns_ = monotonic_ns();
  // The connect resolves the host name (blocking): on a thread of its own, so that the main
  // loop goes on (uplink_connect.hpp); the job's eventfd reports in this epoll set.
  auto job = ConnectJob::start(std::move(*s));
  if (!job) {
    fail(uplink::Failure::network, job.error().message);
    return;
  }
  connect_job_ = std::move(*job);
  epoll_event ev{};
  ev.events = EPOLLIN;
  ev.data.fd = connect_job_->fd();
  epoll_ctl(ep_, EPOLL_CTL_ADD, connect_job_->fd(), &ev);
  spdlog::debug("uplink {}: connecting to {}", cfg_.name, status_.broker);
}

void UplinkService::finish_connect() {
  Status outcome;
  auto s = connect_job_->take(&outcome);
  abandon_connect();  // finished: only its eventfd leaves the set
  if (!outcome) {
    fail(uplink::Failure::network, outcome.error().message);
    return;
  }
  session_ = std::move(s);
  watch_socket();
}

void UplinkService::abandon_connect() {
  if (!connect_job_) return;
  epoll_ctl(ep_, EPOLL_CTL_DEL, connect_job_->fd(), nullptr);
  connect_job_.reset();
}

void UplinkService::fail(uplink::Failure why, const std::string& error) {
  const bool was_connected = state_ == State::connected;
  unwatch_socket();
  abandon_connect();
  session_.reset();
  in_flight_.clear();
  const MonoTime now = mono_now();
  const MonoTime next = was_connected ? backoff_.lost(now) : backoff_.failed(now, why);
  error_ = error;
  status_.last_error = error;
  status_.next_attempt_utc_ns = utc_ns() + Nanos(next - now).count();
  state_ = why == uplink::Failure::auth ? State::auth_failed : State::backoff;
  const double wait_s = std::chrono::duration<double>(next - now).count();
  if (was_connected) {
    spdlog::warn("uplink {}: connection to {} lost: {}; again in {:.1f} s", cfg_.name,
                 status_.broker, error, wait_s);
    hooks_.event({plumb::now(), storage::EventKind::uplink_disconnected, "",
                  fmt::format("{}: {}", status_.broker, error)});
  } else if (why == uplink::Failure::auth) {
    spdlog::error(
        "uplink {}: {} refused the credentials: {}; again in {:.1f} s (check "
        "uplink.username and the password file)",
        cfg_.name, status_.broker, error, wait_s);
    if (!auth_streak_) {
      hooks_.event({plumb::now(), storage::EventKind::uplink_auth_failed, "",
                    fmt::format("{}: {}", status_.broker, error)});
    }
    auth_streak_ = true;
  } else {
    spdlog::warn("uplink {}: cannot connect to {}: {}; again in {:.1f} s", cfg_.name,
                 status_.broker, error, wait_s);
  }
}

void UplinkService::watch_socket() {
  const int fd = session_ ? session_->fd() : -1;
  const bool out = session_ && session_->want_write();
  if (fd == watched_fd_ && out == watched_out_) return;
  if (watched_fd_ >= 0 && watched_fd_ != fd) unwatch_socket();
  if (fd < 0) return;
  epoll_event ev{};
  ev.events = EPOLLIN | (out ? EPOLLOUT : 0u);
  ev.data.fd = fd;
  epoll_ctl(ep_, fd == watched_fd_ ? EPOLL_CTL_MOD : EPOLL_CTL_ADD, fd, &ev);
  watched_fd_ = fd;
  watched_out_ = out;
}

void UplinkService::unwatch_socket() {
  if (watched_fd_ >= 0) epoll_ctl(ep_, EPOLL_CTL_DEL, watched_fd_, nullptr);
  watched_fd_ = -1;
  watched_out_ = false;
}

void UplinkService::service() {
  if (state_ == State::stopped) return;
  epoll_event evs[4];
  const int n = epoll_wait(ep_, evs, 4, 0);
  bool timer = false;
  for (int i = 0; i < n; ++i) {
    if (evs[i].data.fd == timer_fd_) {
      std::uint64_t expirations = 0;
      if (read(timer_fd_, &expirations, sizeof expirations) > 0) timer = true;
      continue;
    }
    if (connect_job_ && evs[i].data.fd == connect_job_->fd()) {
      finish_connect();
      continue;
    }
    if (!session_ || evs[i].data.fd != watched_fd_) continue;
    if (state_ == State::connecting && (evs[i].events & (EPOLLERR | EPOLLHUP)) != 0) {
      // A non-blocking connect that failed (refused, unreachable): libmosquitto does not
      // always report it from its loop calls, and a level-triggered error would spin.
      int err = 0;
      socklen_t len = sizeof err;
      getsockopt(watched_fd_, SOL_SOCKET, SO_ERROR, &err, &len);
      fail(uplink::Failure::network,
           fmt::format("connect to {}: {}", status_.broker,
                       err != 0 ? std::strerror(err) : "connection closed"));
      continue;
    }
    if ((evs[i].events & (EPOLLIN | EPOLLERR | EPOLLHUP)) != 0) {
      // One packet per call (libmosquitto 2.0); TLS may hold more than the socket shows.
      for (int k = 0; k < 8 && session_ && !disconnect_rc_; ++k) {
        if (const int rc = session_->on_readable(); rc != 0) {
          if (!disconnect_rc_) disconnect_rc_ = rc;
          break;
        }
        if (!connack_rc_ && state_ == State::connecting) break;
      }
    }
    if (session_ && !disconnect_rc_ && (evs[i].events & EPOLLOUT) != 0) {
      if (const int rc = session_->on_writable(); rc != 0 && !disconnect_rc_) disconnect_rc_ = rc;
    }
  }
  handle_callbacks();
  if (timer) on_timer();
  if (session_) watch_socket();
  status_.state = state_text();
  status_.in_flight = in_flight_.size();
  status_.cursor_utc_ns = trackers_[kSamples].cursor() == uplink::Key::before_all()
                              ? 0
                              : trackers_[kSamples].cursor().utc_ns;
  board_.set(status_);
}

void UplinkService::handle_callbacks() {
  if (connack_rc_ && state_ == State::connecting) {
    const int rc = *connack_rc_;
    connack_rc_.reset();
    if (rc != 0) {
      const auto text = uplink::connack_text(cfg_.protocol, rc);
      fail(uplink::is_auth_refusal(cfg_.protocol, rc) ? uplink::Failure::auth
                                                      : uplink::Failure::refused,
           "CONNACK: " + text);
      return;
    }
    state_ = State::connected;
    auth_streak_ = false;
    backoff_.connected(mono_now());
    ++status_.connects;
    status_.last_error.clear();
    status_.next_attempt_utc_ns = 0;
    spdlog::info("uplink {}: connected to {}", cfg_.name, status_.broker);
    hooks_.event({plumb::now(), storage::EventKind::uplink_connected, "", status_.broker});
    publish_status();
    if (auto r = storage::Reader::open(db_path_)) {
      start_streams(*r);
    } else {
      fail(uplink::Failure::network, "database: " + r.error().message);
      return;
    }
    pump();
  }
  if (disconnect_rc_ && session_) {
    const int rc = *disconnect_rc_;
    disconnect_rc_.reset();
    std::string why = rc == -1 ? error_ : uplink::mosquitto_error_text(rc);
    if (!connack_rc_ && state_ == State::connecting && why.empty()) why = "connection closed";
    fail(uplink::Failure::network, why);
  }
}

void UplinkService::on_timer() {
  check_clock_step();
  const std::int64_t now = monotonic_ns();
  if (state_ == State::backoff || state_ == State::auth_failed) {
    if (mono_time(now) >= backoff_.next_attempt()) attempt();
    return;
  }
  if (connect_job_ && now - connect_started_mono_ns_ > kConnectTimeoutNs) {
    // Still resolving (a DNS server that does not answer): given up like a stalled connect.
    fail(uplink::Failure::network, fmt::format("{} not resolved and connected within {} s",
                                               cfg_.broker_host, kConnectTimeoutNs / kNsPerS));
    return;
  }
  if (!session_) return;
  if (const int rc = session_->misc(); rc != 0 && rc != 4 /* MOSQ_ERR_NO_CONN: not yet */) {
    disconnect_rc_ = rc;
    handle_callbacks();
    return;
  }
  if (state_ == State::connecting) {
    // TLS data may be buffered: read once more; then the connect deadline.
    if (const int rc = session_->on_readable(); rc != 0 && !disconnect_rc_) disconnect_rc_ = rc;
    handle_callbacks();
    if (state_ == State::connecting && now - connect_started_mono_ns_ > kConnectTimeoutNs) {
      fail(uplink::Failure::network,
           fmt::format("no CONNACK within {} s", kConnectTimeoutNs / kNsPerS));
    }
    return;
  }
  if (state_ != State::connected) return;
  (void)session_->on_readable();
  handle_callbacks();
  if (state_ != State::connected) return;
  for (const auto& [mid, f] : in_flight_) {
    if (now - f.sent_mono_ns > cfg_.ack_timeout_s * kNsPerS) {
      fail(uplink::Failure::network,
           fmt::format("message {} not acknowledged within {} s", mid, cfg_.ack_timeout_s));
      return;
    }
  }
  pump();
}

void UplinkService::publish_status() {
  if (!session_) return;
  const auto payload =
      uplink::status_payload(tower_id_, "online", "", utc_ns(), std::string(plumb::kVersion));
  if (auto mid = session_->publish(topics_.status(), payload, true); !mid) {
    spdlog::warn("uplink {}: {}", cfg_.name, mid.error().message);
  }
}

void UplinkService::stop() {
  if (state_ == State::stopped) return;
  save_cursors(true);
  if (session_ && state_ == State::connected) {
    (void)session_->publish(
        topics_.status(),
        uplink::status_payload(tower_id_, "offline", "orderly stop", utc_ns(), ""), true);
    session_->disconnect();
    // Bounded: what is queued goes out now or not at all (the cursor says what was acked).
    const std::int64_t end = monotonic_ns() + 2 * kNsPerS;
    while (session_->fd() >= 0 && session_->want_write() && monotonic_ns() < end) {
      pollfd p{session_->fd(), POLLOUT, 0};
      if (poll(&p, 1, 100) > 0 && session_->on_writable() != 0) break;
    }
  }
  unwatch_socket();
  abandon_connect();
  session_.reset();
  state_ = State::stopped;
  status_.state = state_text();
  board_.set(status_);
}

}  // namespace plumb::daemon
