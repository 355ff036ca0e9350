// SPDX-License-Identifier: Apache-2.0
// plumbd's local socket server: a Unix stream socket, non-blocking I/O on one epoll set,
// peer-credential authorisation and the protocol of protocol.hpp (docs/protocol.md).
//
// It runs on the daemon's main thread, inside the loop that also reads the signalfd: the
// main loop polls fd() and calls service(). Nothing here waits on a client: reads and writes
// are non-blocking, each client has an output limit (a client that stops reading is
// disconnected, a watcher that falls behind loses readings, counted), and the number of
// clients is bounded. Polling runs on other threads and never waits on this one.
//
// Nor does the loop wait on storage: requests that read or change it (history, events,
// calib.*) go to a worker lane with a bounded queue (request_worker.hpp; full: error busy),
// whose answers come back through an eventfd in the same epoll set. Each client has at most
// one such request in flight and its later requests wait for it, so replies stay in request
// order; status, latest, tower and watch are answered on the loop meanwhile.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "plumb/daemon/peer_auth.hpp"
#include "plumb/daemon/reload_outcome.hpp"
#include "plumb/protocol/protocol.hpp"
#include "plumb/result.hpp"
#include "plumb/unique_fd.hpp"

namespace plumb::daemon {

class Runtime;
class RequestHandler;
class RequestWorker;

struct SocketServerOptions {
  std::string path;         // socket file; its directory is created when missing
  unsigned mode = 0660;     // socket file mode
  std::string read_group;   // socket file group, and who may read
  std::string admin_group;  // who may change
  std::size_t max_clients = 64;
  // Of max_clients, slots only root and members of admin_group may take (a read-only user
  // cannot lock them out), and the most connections one uid other than root may hold.
  std::size_t reserved_admin_clients = 8;
  std::size_t max_clients_per_uid = 16;
  // A connection with no request, reply or watch traffic for this long is closed (0: never).
  // A watcher and a client waiting for a worker answer are not idle.
  Millis idle_timeout{600'000};
  std::size_t max_output_bytes = 16 * 1024 * 1024;  // queued replies beyond: disconnected
  // Replies queued for all clients together: beyond, only a client with nothing queued gets
  // its next request answered (one at a time), the others wait until some drain; watch lines
  // to a watcher with a backlog are dropped (counted).
  std::size_t max_queued_bytes_total = 4 * 1024 * 1024;
  // Per client: while more than this is queued, its requests are neither answered nor read.
  std::size_t client_reply_hold_bytes = 64 * 1024;
  std::size_t watch_backlog_bytes = 256 * 1024;  // a watch line beyond this is dropped
  Millis watch_period{100};                      // how often watchers are fed
  std::size_t worker_queue = 16;  // per worker lane (read, change); beyond: error busy
  std::chrono::milliseconds storage_wait{10'000};  // calib.apply/rollback: writer's answer
  // When the daemon started (status's daemon.started_utc_ns): before its first poll, and
  // kept when a reload moves the socket. 0: when this server starts.
  std::int64_t started_utc_ns = 0;
  // Tests: runs on a worker thread before each request it answers (e.g. to hold one).
  std::function<void(const protocol::Request&)> worker_hook;
};

class SocketServer {
 public:
  // Binds and listens (a stale socket file is replaced; a live daemon on it is an error).
  static Result<std::unique_ptr<SocketServer>> start(Runtime& runtime, SocketServerOptions options);
  ~SocketServer();  // closes every client and removes the socket file
  SocketServer(const SocketServer&) = delete;
  SocketServer& operator=(const SocketServer&) = delete;

  // The epoll fd: readable when service() has something to do.
  [[nodiscard]] int fd() const noexcept { return epoll_.get(); }
  // Milliseconds until service() must run again for watchers (-1: only when fd() is ready).
  [[nodiscard]] int timeout_ms() const noexcept;
  // Accepts, reads, answers, writes; never blocks on a client.
  void service();
  // A client asked for a configuration reload (the main loop performs it, as for SIGHUP).
  // The client's `reload` is answered by reload_done(), once the reload is done.
  bool take_reload_request() noexcept;
  // Answers every `reload` request taken so far with the outcome (applied or refused).
  void reload_done(const ReloadOutcome& outcome);
  // Problems of the access set-up for `status` (a configured group that does not exist).
  [[nodiscard]] const std::vector<std::string>& access_warnings() const noexcept {
    return access_warnings_;
  }
  [[nodiscard]] std::size_t clients() const noexcept { return clients_.size(); }
  // Reply bytes queued for all clients together (bounded by max_queued_bytes_total, plus
  // at most one reply per client).
  [[nodiscard]] std::size_t queued_bytes() const noexcept { return queued_bytes_; }
  // After a reload: the access groups may have changed.
  void refresh_groups();

 private:
  struct Client;
  SocketServer(Runtime& runtime, SocketServerOptions options);
  void accept_clients();
  void on_readable(Client& c);
  void process_lines(Client& c);
  void answer_lines(Client& c);  // one pass of process_lines, then flush
  void flush(Client& c);
  void update_interest(Client& c);
  void close_client(int fd);
  void feed_watchers();
  void note_denied(const PeerCredentials& peer, const std::string& method);
  void take_worker_answers();
  // Admission of a new connection (reserved slots, per-uid cap); the refusal text or empty.
  std::string refusal_for(const PeerCredentials& peer, PeerAccess access) const;
  // Output accounting: every queued byte goes through these (queued_bytes_).
  void queue(Client& c, std::string_view text);
  void close_idle_clients(MonoTime now);
  void resume_blocked_clients();
  void give_memory_back();

  Runtime& runtime_;
  SocketServerOptions opt_;
  AccessGroups groups_;
  UniqueFd listen_;
  UniqueFd epoll_;
  std::map<int, std::unique_ptr<Client>> clients_;
  std::unique_ptr<RequestHandler> handler_;
  std::unique_ptr<RequestWorker> worker_;  // destroyed before the clients it answers
  std::uint64_t next_serial_ = 0;
  bool reload_requested_ = false;
  struct ReloadWaiter {
    int fd;
    std::uint64_t serial;
    std::string id_json;
  };
  std::vector<ReloadWaiter> reload_waiters_;  // `reload` requests not answered yet
  std::vector<std::string> access_warnings_;
  MonoTime next_watch_{};
  // sensor -> monotonic time of the last reading sent: readings are told apart by the
  // monotonic clock, so a wall clock stepped back does not silence watch (issue 17).
  std::map<std::string, std::int64_t> watch_last_mono_ns_;
  std::size_t queued_bytes_ = 0;
  bool blocked_by_total_ = false;  // some client waits for the total to drain
  bool trim_wanted_ = false;       // a large buffer was freed: malloc_trim at the next service
  MonoTime last_trim_{};
  MonoTime next_idle_check_{};
  MonoTime denial_window_{};
  int denials_in_window_ = 0;
};

}  // namespace plumb::daemon
