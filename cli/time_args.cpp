// SPDX-License-Identifier: Apache-2.0
// plumbctl's table times and command-line times (time_args.hpp).
#include "time_args.hpp"

#include <fmt/format.h>

#include <CLI/CLI.hpp>

#include "plumb/time.hpp"
#include "plumb/time_text.hpp"

namespace plumbctl {
namespace {

bool g_local = false;  // written once while the command line is parsed (main thread)

// "2026-12-17 21:40:00Z" is 20 characters, "2026-12-17 16:40:00-05:00" 25.
constexpr std::size_t kUtcWidth = 20;
constexpr std::size_t kLocalWidth = 25;

}  // namespace

void set_local_times(bool local) { g_local = local; }

void add_local_flag(CLI::App* cmd) {
  cmd->add_flag_callback(
      "--local", [] { set_local_times(true); },
      "times in the local zone (TZ) with their offset, and times given without a zone are "
      "local (default: UTC, printed with a Z)");
}
bool local_times() { return g_local; }

std::string table_time(std::int64_t utc_ns) {
  return g_local ? plumb::format_local_with_offset(utc_ns) : plumb::format_table_utc(utc_ns);
}

std::string time_heading(std::string_view name) {
  return fmt::format("{:<{}}", name, g_local ? kLocalWidth : kUtcWidth);
}

plumb::Result<std::int64_t> parse_cli_time(const std::string& text, std::int64_t now_utc_ns) {
  return plumb::parse_time(text, now_utc_ns, g_local);
}

std::string time_forms_help() { return std::string(plumb::kTimeInputForms); }

bool parse_span(const std::string& from, const std::string& to, std::string_view prefix,
                std::int64_t& from_utc_ns, std::int64_t& to_utc_ns) {
  const std::int64_t now = plumb::utc_ns();
  auto f = parse_cli_time(from, now);
  auto t = parse_cli_time(to, now);
  if (!f || !t) {
    fmt::print(stderr, "plumbctl: {}{}\n", prefix, (!f ? f.error() : t.error()).message);
    return false;
  }
  from_utc_ns = *f;
  to_utc_ns = *t;
  return true;
}

}  // namespace plumbctl
