// SPDX-License-Identifier: Apache-2.0
// Internal to plumbd's socket server: one client's state and the buffer limits shared by
// socket_server.cpp, socket_accept.cpp and socket_client_io.cpp.
#pragma once

#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "plumb/daemon/socket_server.hpp"

namespace plumb::daemon {

namespace socket_detail {

inline constexpr std::size_t kReadChunkBytes = 16 * 1024;
inline constexpr std::size_t kReadPerServiceBytes = 256 * 1024;  // fairness between clients
inline constexpr int kDenialEventsPerMinute = 20;                // more are logged, not stored
// A client's buffer of this capacity or more is released when it empties (not kept for
// the next reply), and freeing one asks the allocator to give memory back (malloc_trim):
// a client that queued megabytes must not leave the daemon's RSS high after it leaves.
inline constexpr std::size_t kKeepBufferBytes = 64 * 1024;
inline constexpr Nanos kTrimPeriod = std::chrono::seconds(1);  // at most one malloc_trim a second
inline constexpr Nanos kIdleCheckPeriod = std::chrono::seconds(1);

// Releases a buffer's memory when it is large (std::string keeps its capacity on clear).
inline void release_if_large(std::string& s, bool& trim_wanted) {
  if (s.capacity() < kKeepBufferBytes) return;
  std::string().swap(s);
  trim_wanted = true;
}

}  // namespace socket_detail

struct SocketServer::Client {
  UniqueFd fd;
  PeerCredentials peer;
  PeerAccess access = PeerAccess::none;
  std::string in;
  std::string out;
  std::size_t out_offset = 0;
  bool discarding = false;  // skipping the rest of an oversize line
  bool watching = false;
  std::string watch_id = "null";
  std::string watch_sensor;
  std::uint64_t watch_dropped = 0;
  MonoTime last_io{};  // last byte read or written, or worker answer taken
  bool close_after_flush = false;
  // The peer shut its sending side (`nc -U`, socat, a here-document): what it sent is still
  // answered, then the connection is closed; a watcher keeps its stream until it leaves.
  bool read_closed = false;
  std::uint32_t events = 0;  // current epoll interest
  std::uint64_t serial = 0;  // tells a reused fd from this client for worker answers
  bool in_flight = false;    // a request of this client is with a worker
  std::shared_ptr<std::atomic<bool>> gone = std::make_shared<std::atomic<bool>>(false);
  [[nodiscard]] std::size_t pending() const { return out.size() - out_offset; }
};

}  // namespace plumb::daemon
