// SPDX-License-Identifier: Apache-2.0
// plumbctl's times for people and from the command line (issue 13 "Times";
// docs/conventions.md §8): UTC with a Z unless --local, and every printed form accepted back.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "plumb/result.hpp"

namespace CLI {
class App;
}

namespace plumbctl {

// Adds --local to a command (every command that prints or reads times).
void add_local_flag(CLI::App* cmd);

// --local: tables print the local time with its offset, and times without a zone on the
// command line are local. Set while the command line is parsed, before any command runs.
void set_local_times(bool local);
[[nodiscard]] bool local_times();

// A table cell: "2026-12-17 21:40:00Z", or with --local "2026-12-17 16:40:00-05:00".
std::string table_time(std::int64_t utc_ns);
// A table's time column heading, padded to the width of table_time's cells (so that a header
// printed with {:<20} lines up with the cells in both modes).
std::string time_heading(std::string_view name);

// A command-line time (plumb::parse_time), local with --local.
plumb::Result<std::int64_t> parse_cli_time(const std::string& text, std::int64_t now_utc_ns);

// For --help texts: "TIME: now, -15m, ..."
std::string time_forms_help();

// What a history request asks for (plumbctl history, plumbctl plot history; the daemon's
// history method, docs/protocol.md): the times as given on the command line.
struct HistoryArgs {
  std::string sensor;
  std::string from = "-1d";
  std::string to = "now";
  std::int64_t points = 1000;
  bool raw = false;  // the raw device axes x_deg/y_deg instead of the corrected xt/yt
};

// --from and --to as UTC ns (parse_cli_time). When one does not parse: false, after
// "plumbctl: <prefix><the error>" on stderr (prefix e.g. "plot history: ").
bool parse_span(const std::string& from, const std::string& to, std::string_view prefix,
                std::int64_t& from_utc_ns, std::int64_t& to_utc_ns);

}  // namespace plumbctl
