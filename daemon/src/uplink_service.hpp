// SPDX-License-Identifier: Apache-2.0
// The MQTT uplink inside plumbd (docs/uplink.md): the connection's state machine
// (uplink_service.cpp) and the streams read from the database and published
// (uplink_pump.cpp). Runs on the main thread: its timerfd and the broker's socket are in an
// epoll set the main loop watches (UplinkHost, plumb/daemon/uplink_host.hpp).
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>

#include "plumb/config/config.hpp"
#include "plumb/daemon/clock_step.hpp"
#include "plumb/daemon/uplink_status.hpp"
#include "plumb/storage/reader.hpp"
#include "plumb/storage/types.hpp"
#include "plumb/uplink/backoff.hpp"
#include "plumb/uplink/payload.hpp"
#include "plumb/uplink/session.hpp"
#include "plumb/uplink/stream.hpp"
#include "uplink_connect.hpp"

namespace plumb::daemon {

struct UplinkHooks {
  std::function<void(storage::Event)> event;          // stored (and so published) like any
  std::function<void(storage::UplinkCursor)> cursor;  // committed with the next batch
};

class UplinkService {
 public:
  UplinkService(const config::Config& cfg, int epoll_fd, UplinkHooks hooks,
                UplinkStatusBoard& board);
  ~UplinkService();
  UplinkService(const UplinkService&) = delete;
  UplinkService& operator=(const UplinkService&) = delete;

  // After every wake-up of the main loop: socket I/O, the timer, reading and publishing.
  void service();
  // Publishes "offline" (retained), stores the cursors and disconnects (bounded: 2 s).
  void stop();

 private:
  enum class State : std::uint8_t { connecting, connected, backoff, auth_failed, stopped };
  enum StreamId : std::size_t { kSamples = 0, kTower = 1, kEvents = 2, kStreams = 3 };
  struct InFlight {
    std::size_t stream = 0;
    std::uint64_t batch = 0;
    std::int64_t sent_mono_ns = 0;
  };
  struct Message {
    std::string topic;
    std::string payload;
    bool retain = false;
  };

  // uplink_service.cpp: connection
  void on_timer();
  void attempt();
  void handle_callbacks();
  void fail(uplink::Failure why, const std::string& error);
  void finish_connect();   // the connect job reported: watch the socket, or fail
  void abandon_connect();  // a connect job still running is left to finish on its own
  void watch_socket();
  void unwatch_socket();
  void publish_status();
  [[nodiscard]] std::string broker_text() const;
  const char* state_text() const;

  // uplink_clock.cpp: a step of the wall clock back (docs/uplink.md "Clock steps")
  void check_clock_step();
  // At start: the wall clock behind the newest stored row (a step back while plumbd was not
  // running) holds the samples and tower streams as a step seen now would.
  void hold_if_clock_behind_store(storage::Reader& r);
  [[nodiscard]] std::int64_t step_margin_ns() const;

  // uplink_pump.cpp: streams
  void load_cursors();
  void start_streams(storage::Reader& r);
  void pump();
  bool pump_samples(storage::Reader& r, bool backlog);
  bool pump_tower(storage::Reader& r, bool backlog);
  bool pump_events(storage::Reader& r, bool backlog);
  std::optional<uplink::Key> samples_head(storage::Reader& r);
  std::optional<uplink::Key> tower_head(storage::Reader& r);
  std::optional<uplink::Key> events_head(storage::Reader& r);
  void check_gap(storage::Reader& r);
  // Publishes the messages as one batch of `stream` covering span; false: the window is full.
  bool send(std::size_t stream, uplink::Span span, const std::vector<Message>& messages,
            bool backlog);
  std::size_t free_window() const;
  void save_cursors(bool force);
  void count_backlog(storage::Reader& r);

  config::Uplink cfg_;
  std::string tower_id_;
  std::string tower_base_;
  std::size_t sensors_ = 1;
  std::string db_path_;
  int ep_;
  int timer_fd_ = -1;
  UplinkHooks hooks_;
  UplinkStatusBoard& board_;
  uplink::Topics topics_;

  State state_ = State::backoff;
  std::unique_ptr<uplink::MqttSession> session_;
  // While the host name is resolved and the TCP connect started (uplink_connect.hpp): the
  // session is the job's, session_ is null and the state is connecting.
  std::unique_ptr<ConnectJob> connect_job_;
  int watched_fd_ = -1;
  bool watched_out_ = false;
  std::int64_t connect_started_mono_ns_ = 0;
  uplink::ReconnectBackoff backoff_;
  // Set inside libmosquitto's callbacks, acted upon after the call returns.
  std::optional<int> connack_rc_;
  std::optional<int> disconnect_rc_;
  std::string error_;
  bool auth_streak_ = false;

  std::array<uplink::StreamTracker, kStreams> trackers_;
  std::array<std::int64_t, kStreams> saved_cursor_sub_{};
  std::map<int, InFlight> in_flight_;  // by message id
  uplink::RateLimiter backlog_rate_;
  std::int64_t last_cursor_save_mono_ns_ = 0;
  std::int64_t last_backlog_count_mono_ns_ = 0;
  std::int64_t last_tower_bucket_ = -1;   // tower_period_s bucket of the last tower instant sent
  std::int64_t last_tower_instant_ = -1;  // and that instant (its levels all go)
  UplinkStatus status_;
  // Steps of the wall clock (its own watch: the comparison works from the timer's ticks), and
  // while the streams are held after a step back, the UTC time after which they resume.
  ClockStepWatch clock_watch_;
  std::optional<std::int64_t> step_resume_utc_ns_;
};

}  // namespace plumb::daemon
