// SPDX-License-Identifier: Apache-2.0
// plumbd's Unix socket server: start, the service loop, answers and watch streams
// (socket_server.hpp; accepting: socket_accept.cpp; a client's reads and writes:
// socket_client_io.cpp).
#include "plumb/daemon/socket_server.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <sys/epoll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <memory>
#include <optional>
#include <variant>

#include "plumb/daemon/runtime.hpp"
#include "plumb/protocol/protocol.hpp"
#include "plumb/time.hpp"
#include "request_handler.hpp"
#include "request_worker.hpp"
#include "sample_json.hpp"
#include "socket_access_note.hpp"
#include "socket_client.hpp"

namespace plumb::daemon {

using namespace socket_detail;

SocketServer::SocketServer(Runtime& runtime, SocketServerOptions options)
    : runtime_(runtime), opt_(std::move(options)) {}

SocketServer::~SocketServer() {
  for (auto& [fd, c] : clients_) c->gone->store(true);
  worker_.reset();  // joins the lanes
  clients_.clear();
  if (listen_.valid()) {
    listen_.reset();
    ::unlink(opt_.path.c_str());
    remove_access_note(opt_.path);
  }
}

Result<std::unique_ptr<SocketServer>> SocketServer::start(Runtime& runtime,
                                                          SocketServerOptions options) {
  std::unique_ptr<SocketServer> s(new SocketServer(runtime, std::move(options)));
  const auto& path = s->opt_.path;
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  if (path.empty() || path.size() >= sizeof(addr.sun_path)) {
    return fail(Errc::invalid_argument,
                fmt::format("socket path '{}' is empty or longer than {} bytes", path,
                            sizeof(addr.sun_path) - 1));
  }
  std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
  std::error_code ec;
  const auto dir = std::filesystem::path(path).parent_path();
  if (!dir.empty()) std::filesystem::create_directories(dir, ec);

  s->listen_ = UniqueFd(::socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0));
  if (!s->listen_.valid())
    return fail(Errc::io_error, fmt::format("socket: {}", std::strerror(errno)));
  // A socket file nobody answers on is stale (a crash); one somebody answers on is a live
  // daemon, which we do not steal from.
  {
    UniqueFd probe(::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0));
    if (probe.valid() &&
        ::connect(probe.get(), reinterpret_cast<const sockaddr*>(&addr), sizeof addr) == 0) {
      return fail(Errc::io_error, fmt::format("{}: another plumbd is answering there", path));
    }
    ::unlink(path.c_str());
  }
  if (::bind(s->listen_.get(), reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
    return fail(Errc::io_error, fmt::format("bind {}: {}", path, std::strerror(errno)));
  }
  s->refresh_groups();
  if (s->groups_.read_gid) {
    if (::chown(path.c_str(), static_cast<uid_t>(-1), *s->groups_.read_gid) != 0) {
      spdlog::warn("socket {}: chown to group {}: {}", path, s->opt_.read_group,
                   std::strerror(errno));
    }
  }
  if (::chmod(path.c_str(), s->opt_.mode) != 0) {
    spdlog::warn("socket {}: chmod {:o}: {}", path, s->opt_.mode, std::strerror(errno));
  }
  if (::listen(s->listen_.get(), 128) != 0) {
    return fail(Errc::io_error, fmt::format("listen {}: {}", path, std::strerror(errno)));
  }
  s->epoll_ = UniqueFd(::epoll_create1(EPOLL_CLOEXEC));
  if (!s->epoll_.valid())
    return fail(Errc::io_error, fmt::format("epoll: {}", std::strerror(errno)));
  epoll_event ev{};
  ev.events = EPOLLIN;
  ev.data.fd = s->listen_.get();
  if (::epoll_ctl(s->epoll_.get(), EPOLL_CTL_ADD, s->listen_.get(), &ev) != 0) {
    return fail(Errc::io_error, fmt::format("epoll_ctl: {}", std::strerror(errno)));
  }
  const std::int64_t started = s->opt_.started_utc_ns != 0 ? s->opt_.started_utc_ns : utc_ns();
  s->handler_ = std::make_unique<RequestHandler>(runtime, started, s->opt_.storage_wait);
  s->handler_->set_access_warnings(s->access_warnings_);
  auto worker = RequestWorker::start(runtime, s->opt_.worker_queue, s->opt_.worker_hook);
  if (!worker) return unexpected(std::move(worker).error());
  s->worker_ = std::move(*worker);
  ev.events = EPOLLIN;
  ev.data.fd = s->worker_->event_fd();
  if (::epoll_ctl(s->epoll_.get(), EPOLL_CTL_ADD, s->worker_->event_fd(), &ev) != 0) {
    return fail(Errc::io_error, fmt::format("epoll_ctl: {}", std::strerror(errno)));
  }
  spdlog::info("socket {} (mode {:o}, group {}); read: root, {}; change: root, {}", path,
               s->opt_.mode, s->groups_.read_gid ? s->opt_.read_group : std::string("unchanged"),
               s->opt_.read_group, s->opt_.admin_group);
  return s;
}

void SocketServer::refresh_groups() {
  groups_ = resolve_groups(opt_.read_group, opt_.admin_group);
  access_warnings_.clear();
  if (!groups_.read_gid) {
    access_warnings_.push_back(fmt::format(
        "socket.read_group '{}' does not exist: only root may read (create it: groupadd {}, "
        "or systemd-sysusers; then restart plumbd)",
        opt_.read_group, opt_.read_group));
  }
  if (!groups_.admin_gid) {
    access_warnings_.push_back(fmt::format(
        "socket.admin_group '{}' does not exist: only root may change (create it: groupadd {})",
        opt_.admin_group, opt_.admin_group));
  }
  for (const auto& w : access_warnings_) spdlog::warn("socket: {}", w);
  if (handler_) handler_->set_access_warnings(access_warnings_);
  write_access_note(opt_.path, opt_.read_group, groups_.read_gid.has_value(), opt_.admin_group,
                    groups_.admin_gid.has_value());
}

void SocketServer::reload_done(const ReloadOutcome& outcome) {
  const std::string result = reload_outcome_json(outcome);
  auto waiters = std::move(reload_waiters_);
  reload_waiters_.clear();
  for (const auto& w : waiters) {
    const auto it = clients_.find(w.fd);
    if (it == clients_.end() || it->second->serial != w.serial) continue;  // it left
    Client& c = *it->second;
    queue(c, protocol::ok_reply(w.id_json, result));
    c.in_flight = false;
    c.last_io = mono_now();
    process_lines(c);  // its requests that waited, then flush
  }
}

int SocketServer::timeout_ms() const noexcept {
  const bool watchers = std::any_of(clients_.begin(), clients_.end(),
                                    [](const auto& kv) { return kv.second->watching; });
  std::optional<MonoTime> next;  // the next timed task, if any
  auto at = [&next](MonoTime t) { next = next ? std::min(*next, t) : t; };
  if (watchers) at(next_watch_);
  if (opt_.idle_timeout > Millis(0) && !clients_.empty()) at(next_idle_check_);
  if (trim_wanted_) at(last_trim_ + kTrimPeriod);
  if (!next) return -1;
  const Nanos left = *next - mono_now();
  return left <= Nanos(0) ? 0
                          : static_cast<int>(std::chrono::duration_cast<Millis>(left).count() + 1);
}

bool SocketServer::take_reload_request() noexcept {
  const bool r = reload_requested_;
  reload_requested_ = false;
  return r;
}

void SocketServer::service() {
  epoll_event events[64];
  const int n = ::epoll_wait(epoll_.get(), events, 64, 0);
  for (int i = 0; i < n; ++i) {
    const int fd = events[i].data.fd;
    if (fd == listen_.get()) {
      accept_clients();
      continue;
    }
    if (fd == worker_->event_fd()) {
      take_worker_answers();
      continue;
    }
    const auto it = clients_.find(fd);
    if (it == clients_.end()) continue;
    Client& c = *it->second;
    if (events[i].events & (EPOLLERR | EPOLLHUP)) {
      close_client(fd);
      continue;
    }
    if (events[i].events & EPOLLOUT) {
      flush(c);
      if (!clients_.count(fd)) continue;
      process_lines(c);  // output drained: buffered requests may go on
      if (!clients_.count(fd)) continue;
    }
    if (events[i].events & EPOLLIN) on_readable(c);
  }
  if (mono_now() >= next_watch_) {
    feed_watchers();
    next_watch_ = mono_now() + opt_.watch_period;
  }
  if (blocked_by_total_ && queued_bytes_ < opt_.max_queued_bytes_total) resume_blocked_clients();
  const MonoTime t = mono_now();
  if (opt_.idle_timeout > Millis(0) && t >= next_idle_check_) {
    close_idle_clients(t);
    next_idle_check_ = t + std::min<Nanos>(kIdleCheckPeriod, opt_.idle_timeout);
  }
  give_memory_back();
}

void SocketServer::answer_lines(Client& c) {
  std::size_t start = 0;
  while (!c.in_flight && c.pending() < opt_.client_reply_hold_bytes) {
    const std::size_t nl = c.in.find('\n', start);
    if (nl == std::string::npos) break;
    // The total is full: only a client that has read all its replies gets one more, so
    // clients that do not read cannot starve those that do (resumed by service()).
    if (queued_bytes_ >= opt_.max_queued_bytes_total && c.pending() > 0) {
      blocked_by_total_ = true;
      break;
    }
    std::string_view line(c.in.data() + start, nl - start);
    start = nl + 1;
    if (c.discarding) {  // the tail of an oversize request
      c.discarding = false;
      continue;
    }
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (line.find_first_not_of(" \t") == std::string_view::npos) continue;
    std::string id = "null";
    auto req = protocol::parse_request(line, utc_ns(), &id);
    if (!req) {
      queue(c, protocol::error_reply(id, req.error().code, req.error().message));
      continue;
    }
    const bool change = protocol::access_of(req->method) == protocol::Access::change;
    if (c.access == PeerAccess::none || (change && c.access != PeerAccess::change)) {
      note_denied(c.peer, protocol::to_string(req->method));
      const std::string& group = change ? opt_.admin_group : opt_.read_group;
      queue(c, protocol::error_reply(
                   req->id_json, protocol::ErrorCode::permission_denied,
                   fmt::format("{} needs root or membership of the group '{}' (you are {})",
                               protocol::to_string(req->method), group, c.peer.describe())));
      continue;
    }
    const auto lane = handler_->lane_of(*req);
    if (lane && worker_->full(*lane)) {
      queue(c, protocol::error_reply(
                   req->id_json, protocol::ErrorCode::busy,
                   fmt::format("{} requests that {} storage are waiting already; try again shortly",
                               opt_.worker_queue, *lane == Lane::read ? "read" : "change")));
      continue;
    }
    if (req->method == protocol::Method::reload) {
      // Answered once the main loop has reloaded (reload_done): applied or refused.
      reload_requested_ = true;
      reload_waiters_.push_back({c.fd.get(), c.serial, req->id_json});
      c.in_flight = true;  // its next requests wait, as for a worker's answer
      continue;
    }
    auto answer = handler_->handle(*req, c.peer, clients_.size());
    if (auto* slow = std::get_if<SlowRequest>(&answer)) {
      WorkerJob job{c.fd.get(), c.serial, c.gone, std::move(*slow)};
      if (!worker_->submit(job)) {  // not after full() on this thread; kept for safety
        queue(c, protocol::error_reply(req->id_json, protocol::ErrorCode::busy,
                                       "the storage request queue is full; try again shortly"));
        continue;
      }
      c.in_flight = true;  // the next requests of this client wait for its answer
      continue;
    }
    queue(c, std::get<std::string>(answer));
    if (req->method == protocol::Method::watch) {
      c.watching = true;
      c.watch_id = req->id_json;
      c.watch_sensor = req->sensor;
    }
  }
  c.in.erase(0, start);
  if (c.in.empty()) release_if_large(c.in, trim_wanted_);
  if (c.read_closed && !c.in_flight && !c.watching && c.in.find('\n') == std::string::npos) {
    c.close_after_flush = true;  // everything it sent is answered once the output is out
  }
  flush(c);
}

void SocketServer::feed_watchers() {
  std::vector<Client*> watchers;
  for (auto& [fd, c] : clients_) {
    if (c->watching) watchers.push_back(c.get());
  }
  if (watchers.empty()) {
    watch_last_mono_ns_.clear();
    return;
  }
  std::vector<std::pair<std::string, std::string>> fresh;  // sensor, line payload
  for (const auto& v : runtime_.sensors()) {
    if (!v.latest) continue;
    auto& last = watch_last_mono_ns_[v.id];
    if (v.latest->time.mono_ns <= last) continue;
    last = v.latest->time.mono_ns;
    fresh.emplace_back(v.id, sample_json(*v.latest));
  }
  std::vector<int> keys;
  for (Client* c : watchers) {
    for (const auto& [sensor, payload] : fresh) {
      if (!c->watch_sensor.empty() && c->watch_sensor != sensor) continue;
      if (c->pending() > opt_.watch_backlog_bytes ||
          (queued_bytes_ >= opt_.max_queued_bytes_total && c->pending() > 0)) {
        ++c->watch_dropped;
        continue;
      }
      queue(*c, protocol::stream_line(c->watch_id, "reading", payload));
    }
    keys.push_back(c->fd.get());
  }
  for (int k : keys) {
    if (auto it = clients_.find(k); it != clients_.end()) flush(*it->second);
  }
}

void SocketServer::take_worker_answers() {
  for (auto& done : worker_->take_done()) {
    const auto it = clients_.find(done.client_key);
    // The client left (its fd may have been reused by a newer one): nothing to deliver.
    if (it == clients_.end() || it->second->serial != done.client_serial) continue;
    Client& c = *it->second;
    queue(c, done.reply);
    c.in_flight = false;
    c.last_io = mono_now();
    process_lines(c);  // its requests that waited, then flush
  }
}

}  // namespace plumb::daemon
