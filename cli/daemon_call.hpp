// SPDX-License-Identifier: Apache-2.0
// One request to plumbd and what plumbctl's daemon commands share around it (the files
// *_cmd.cpp that talk to plumbd; docs/protocol.md): the common options, the exit code of a
// failure (commands.hpp), and the cells of their tables.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "daemon_client.hpp"
#include "plumb/protocol/vocabulary.hpp"

namespace CLI {
class App;
}

namespace plumbctl {

// The options of every daemon command.
struct DaemonArgs {
  std::string socket;  // empty: default_socket_path()
  bool json = false;   // --json: the reply's result for scripts
  bool csv = false;    // --csv where a command has it (csv_out.hpp)
};

// --socket, --json (with_json) and --local on a command.
void add_daemon_options(CLI::App* cmd, DaemonArgs& a, bool with_json = true);

// The exit code of a connection failure, and of an error reply's code (commands.hpp).
int exit_for(ClientErrc e);
int exit_for_daemon_error(std::int64_t code);

// Sends one request; on success *result holds the reply's "result". Prints the failure and
// returns its exit code otherwise. A busy reply (the request was not taken) is sent again
// for about 10 s first (docs/protocol.md "Errors").
int call_daemon(const DaemonArgs& a, plumb::protocol::Method method,
                const nlohmann::ordered_json& params, nlohmann::ordered_json* result,
                int timeout_ms = 30'000);
// The same with only a socket (empty: the default), for the commands of other groups.
int daemon_call(const std::string& socket, plumb::protocol::Method method,
                const nlohmann::ordered_json& params, nlohmann::ordered_json* result);

// history's parameters for a span already parsed (HistoryArgs, time_args.hpp).
struct HistoryArgs;
nlohmann::ordered_json history_params(const HistoryArgs& a, std::int64_t from_utc_ns,
                                      std::int64_t to_utc_ns);
// "since" for tower and tower.history: "reference" or a time as utc_ns. False, after
// "plumbctl: <prefix>--since: <error> (or "reference")" on stderr, when not a time.
bool since_param(const std::string& text, std::string_view prefix, nlohmann::ordered_json& p);

// Table cells: a number with `decimals` ("-" when not a number), a time (table_time; "-"
// when not an integer), and the whole result for --json.
std::string num(const nlohmann::ordered_json& v, int decimals = 4);
std::string local_of(const nlohmann::ordered_json& utc_ns);
void print_json(const nlohmann::ordered_json& j);

}  // namespace plumbctl
