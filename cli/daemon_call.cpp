// SPDX-License-Identifier: Apache-2.0
// One request to plumbd, with the busy retry and the exit codes (daemon_call.hpp).
#include "daemon_call.hpp"

#include <fmt/format.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <thread>

#include "commands.hpp"
#include "plumb/protocol/framing.hpp"
#include "plumb/time.hpp"
#include "time_args.hpp"

namespace plumbctl {

using json = nlohmann::ordered_json;
using plumb::protocol::ErrorCode;

void add_daemon_options(CLI::App* cmd, DaemonArgs& a, bool with_json) {
  cmd->add_option("--socket", a.socket,
                  "plumbd's socket (default $PLUMB_SOCKET or /run/plumb/plumbd.sock)");
  if (with_json) cmd->add_flag("--json", a.json, "JSON output for scripts");
  add_local_flag(cmd);
}

int exit_for(ClientErrc e) {
  switch (e) {
    case ClientErrc::not_running:
      return kExitUnavailable;
    case ClientErrc::permission:
      return kExitPermission;
    case ClientErrc::timeout:
    case ClientErrc::closed:
    case ClientErrc::io:
      return kExitUnavailable;
  }
  return kExitInternal;
}

int exit_for_daemon_error(std::int64_t code) {
  const auto c = plumb::protocol::error_code_from_int(code);
  if (!c) return kExitInternal;
  switch (*c) {
    case ErrorCode::invalid_params:
    case ErrorCode::not_found:
      return kExitUsage;
    case ErrorCode::calibration_rejected:
    case ErrorCode::session_rejected:
    case ErrorCode::upload_mismatch:
      return kExitInput;
    case ErrorCode::permission_denied:
      return kExitPermission;
    case ErrorCode::storage_error:
    case ErrorCode::too_many_clients:
    case ErrorCode::unavailable:
    case ErrorCode::busy:
    case ErrorCode::storage_timeout:
      return kExitUnavailable;
    default:
      return kExitInternal;
  }
}

int call_daemon(const DaemonArgs& a, plumb::protocol::Method method, const json& params,
                json* result, int timeout_ms) {
  const std::string socket = a.socket.empty() ? default_socket_path() : a.socket;
  const char* name = plumb::protocol::to_string(method);
  auto client = DaemonClient::connect(socket);
  if (!client) {
    fmt::print(stderr, "plumbctl: {}\n", client.error().message);
    return exit_for(client.error().code);
  }
  const std::string req = plumb::protocol::request_line("1", method, params.dump());
  json reply;
  // A busy reply (the daemon's storage queue is full) means the request was not taken, so
  // it is sent again on the same connection, backing off 0.1, 0.2, 0.4, 0.8, then 1 s, for
  // about 10 s in all, before it is reported (docs/protocol.md, error codes).
  std::chrono::milliseconds backoff{100};
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  for (;;) {
    if (auto s = client->send_line(req); !s) {
      fmt::print(stderr, "plumbctl: {}\n", s.error().message);
      return exit_for(s.error().code);
    }
    auto line = client->read_line(timeout_ms);
    if (!line) {
      fmt::print(stderr, "plumbctl: {}\n", line.error().message);
      return exit_for(line.error().code);
    }
    reply = json::parse(*line, nullptr, false);
    if (reply.is_discarded() || !reply.is_object() || !reply.contains("ok")) {
      fmt::print(stderr, "plumbctl: plumbd sent something that is not a protocol reply\n");
      return kExitInternal;
    }
    const bool busy = !reply["ok"].get<bool>() && reply["error"].is_object() &&
                      reply["error"].value("code", 0) == static_cast<int>(ErrorCode::busy);
    if (!busy || std::chrono::steady_clock::now() + backoff > give_up) break;
    if (backoff.count() == 100) {
      fmt::print(stderr, "plumbctl: {}: plumbd is busy with other storage requests; retrying\n",
                 name);
    }
    std::this_thread::sleep_for(backoff);
    backoff = std::min(backoff * 2, std::chrono::milliseconds(1000));
  }
  if (!reply["ok"].get<bool>()) {
    const auto& e = reply["error"];
    fmt::print(stderr, "plumbctl: {}: {} (error {} {})\n", name, e.value("message", "?"),
               e.value("code", 0), e.value("name", "?"));
    return exit_for_daemon_error(e.value("code", 0));
  }
  *result = reply["result"];
  return kExitOk;
}

int daemon_call(const std::string& socket, plumb::protocol::Method method, const json& params,
                json* result) {
  DaemonArgs a;
  a.socket = socket;
  return call_daemon(a, method, params, result);
}

json history_params(const HistoryArgs& a, std::int64_t from_utc_ns, std::int64_t to_utc_ns) {
  return {
      {"sensor", a.sensor},
      {"from_utc_ns", from_utc_ns},
      {"to_utc_ns", to_utc_ns},
      {"points", a.points},
      {"values", plumb::protocol::to_string(a.raw ? plumb::protocol::HistoryValues::raw
                                                  : plumb::protocol::HistoryValues::corrected)}};
}

bool since_param(const std::string& text, std::string_view prefix, json& p) {
  if (text == "reference") {
    p["since"] = "reference";
    return true;
  }
  auto t = parse_time_arg(text, plumb::utc_ns());
  if (!t) {
    fmt::print(stderr, "plumbctl: {}--since: {} (or \"reference\")\n", prefix, t.error().message);
    return false;
  }
  p["since"] = *t;
  return true;
}

std::string num(const json& v, int decimals) {
  if (v.is_number()) return fmt::format("{:.{}f}", v.get<double>(), decimals);
  return "-";
}

std::string local_of(const json& utc_ns) {
  return utc_ns.is_number_integer() ? format_local_time(utc_ns.get<std::int64_t>())
                                    : std::string("-");
}

void print_json(const json& j) { fmt::print("{}\n", j.dump(2)); }

}  // namespace plumbctl
