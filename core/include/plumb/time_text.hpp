// SPDX-License-Identifier: Apache-2.0
// Times as text: the one formatter and the one parser of plumb (issue 13, "Times";
// docs/conventions.md §8).
//
// Every time plumb prints is one of these, and every one of them is accepted back as input:
// - machine output (JSON "utc" fields, CSV, probe, plumbsim): RFC 3339 UTC with milliseconds,
//   "2026-12-17T21:40:00.123Z";
// - tables for people: "2026-12-17 21:40:00Z" (UTC), or with --local the local time and its
//   offset from UTC, "2026-12-17 16:40:00-05:00";
// - file name stamps: "20261217T214000Z".
// The calendar arithmetic is std::chrono's (C++20 civil calendar: sys_days, year_month_day)
// and the text is fmt's; the local zone's offset comes from the C library's zone database
// (localtime_r's tm_gmtoff, mktime), which is what TZ selects.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "plumb/result.hpp"

namespace plumb {

// "2026-12-17T21:40:00.123Z" (the fraction truncated towards the past, also before 1970).
std::string format_rfc3339_utc_ms(std::int64_t utc_ns);
// "2026-12-17 21:40:00Z": whole seconds, for tables.
std::string format_table_utc(std::int64_t utc_ns);
// "2026-12-17 16:40:00-05:00": the local time (TZ) with its offset, for tables (--local).
std::string format_local_with_offset(std::int64_t utc_ns);
// "20261217T214000Z" (RFC 3339's basic form, whole seconds): file names.
std::string format_compact_utc(std::int64_t utc_ns);

// What parse_time accepts, for --help texts and error messages.
inline constexpr std::string_view kTimeInputForms =
    "now; relative -90s, -15m, -12h, -30d, -2w, -1h30m, now-10m; RFC 3339 "
    "2026-12-17T21:40:00Z, 2026-12-17T21:40:00.250+05:30; 2026-12-17[ 21:40[:00]] (UTC, or "
    "local time with --local)";

// One time given on a command line, as UTC nanoseconds:
// - "now" = now_utc_ns; relative: a sign and one or more NUMBER UNIT parts (units s, m, h, d,
//   w), optionally after "now": "-30d", "-1h30m", "+5m", "now-10m";
// - RFC 3339 with a zone: "YYYY-MM-DD(T| )HH:MM:SS[.fraction](Z|+HH:MM|-HH:MM)", the seconds
//   optional, the offset also as +HHMM or +HH (every form plumb prints);
// - without a zone: "YYYY-MM-DD", "YYYY-MM-DD HH:MM", "YYYY-MM-DD HH:MM:SS[.fraction]" (T
//   or space): UTC, or the local time (TZ) when local is true.
// Errors (Errc::invalid_argument) quote the text, say what is wrong with it and list the
// accepted forms.
Result<std::int64_t> parse_time(std::string_view text, std::int64_t now_utc_ns, bool local = false);
// A time stamp in a file (observation CSV, ...): the absolute forms of parse_time only (no
// "now", nothing relative), UTC when it has no zone.
Result<std::int64_t> parse_timestamp(std::string_view text);

}  // namespace plumb
