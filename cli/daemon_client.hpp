// SPDX-License-Identifier: Apache-2.0
// plumbctl's client side of plumbd's socket protocol (docs/protocol.md): connecting with
// clear failures, line I/O with timeouts, and the time formats of the daemon commands.
#pragma once

#include <cstdint>
#include <string>

#include "plumb/result.hpp"
#include "plumb/unique_fd.hpp"

namespace plumbctl {

using plumb::UniqueFd;  // plumb/unique_fd.hpp

enum class ClientErrc : std::uint8_t {
  not_running,  // no socket file, or nobody listening on it
  permission,   // the socket file's mode/group keep us out
  io,           // anything else (message says what)
  timeout,
  closed,  // the daemon closed the connection
};

struct ClientError {
  ClientErrc code = ClientErrc::io;
  std::string message;  // for people: what happened and what to do
};

// $PLUMB_SOCKET, else /run/plumb/plumbd.sock.
std::string default_socket_path();

class DaemonClient {
 public:
  static plumb::Result<DaemonClient, ClientError> connect(const std::string& path);
  // Sends one request line ('\n' appended).
  plumb::Result<void, ClientError> send_line(const std::string& line, int timeout_ms = 10'000);
  // The next line without its '\n'; timeout_ms < 0 waits for ever.
  plumb::Result<std::string, ClientError> read_line(int timeout_ms = 30'000);

 private:
  explicit DaemonClient(UniqueFd fd) : fd_(std::move(fd)) {}
  UniqueFd fd_;
  std::string buffer_;
};

// A table time for people: UTC with a Z, or with --local the local time and its offset
// (time_args.hpp; docs/conventions.md §8).
std::string format_local_time(std::int64_t utc_ns);
// "2026-12-12T21:30:05.123Z" (for machines: plumb::format_rfc3339_utc_ms).
std::string format_utc_iso(std::int64_t utc_ns);
// A command-line time: every form plumb::parse_time accepts (now, relative, RFC 3339, a date
// and time without zone: UTC, or local with --local). Errors name the accepted forms.
plumb::Result<std::int64_t> parse_time_arg(const std::string& text, std::int64_t now_utc_ns);

}  // namespace plumbctl
