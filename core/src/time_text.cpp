// SPDX-License-Identifier: Apache-2.0
// The one formatter and parser of times as text (time_text.hpp, docs/conventions.md §8).
#include "plumb/time_text.hpp"

#include <fmt/format.h>

#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <ctime>
#include <limits>
#include <optional>

#include "plumb/time.hpp"

namespace plumb {
namespace {

namespace chr = std::chrono;

struct Civil {
  int year = 1970;
  unsigned month = 1, day = 1;
  int hour = 0, minute = 0, second = 0;
  std::int64_t frac_ns = 0;  // 0 ..< 1e9
};

// Floor division: the second a time is in, and the nanoseconds into it (also before 1970).
std::int64_t floor_s(std::int64_t ns) {
  std::int64_t s = ns / kNsPerS;
  if (ns % kNsPerS < 0) --s;
  return s;
}

Civil civil_utc(std::int64_t utc_ns) {
  const std::int64_t s = floor_s(utc_ns);
  const chr::sys_seconds t{chr::seconds{s}};
  const chr::sys_days d = chr::floor<chr::days>(t);
  const chr::year_month_day ymd{d};
  const chr::hh_mm_ss hms{t - d};
  Civil c;
  c.year = static_cast<int>(ymd.year());
  c.month = static_cast<unsigned>(ymd.month());
  c.day = static_cast<unsigned>(ymd.day());
  c.hour = static_cast<int>(hms.hours().count());
  c.minute = static_cast<int>(hms.minutes().count());
  c.second = static_cast<int>(hms.seconds().count());
  c.frac_ns = utc_ns - s * kNsPerS;
  return c;
}

std::string date_time(const Civil& c, char sep) {
  return fmt::format("{:04}-{:02}-{:02}{}{:02}:{:02}:{:02}", c.year, c.month, c.day, sep, c.hour,
                     c.minute, c.second);
}

std::string offset_text(long offset_s) {
  const char sign = offset_s < 0 ? '-' : '+';
  const long a = offset_s < 0 ? -offset_s : offset_s;
  return fmt::format("{}{:02}:{:02}", sign, a / 3600, (a % 3600) / 60);
}

// ---- parsing ---------------------------------------------------------------------------

Unexpected<Error> bad(std::string_view text, std::string_view why) {
  return fail(Errc::invalid_argument,
              fmt::format("time '{}': {}; accepted: {}", text, why, kTimeInputForms));
}

// A cursor over the text with the small readers the grammar needs.
struct Scan {
  std::string_view s;
  std::size_t i = 0;
  [[nodiscard]] bool done() const { return i >= s.size(); }
  [[nodiscard]] char peek() const { return done() ? '\0' : s[i]; }
  bool eat(char c) {
    if (peek() != c) return false;
    ++i;
    return true;
  }
  // Exactly n digits.
  std::optional<int> digits(int n) {
    if (i + static_cast<std::size_t>(n) > s.size()) return std::nullopt;
    int v = 0;
    for (int k = 0; k < n; ++k) {
      const char c = s[i + static_cast<std::size_t>(k)];
      if (c < '0' || c > '9') return std::nullopt;
      v = v * 10 + (c - '0');
    }
    i += static_cast<std::size_t>(n);
    return v;
  }
};

Result<std::int64_t> parse_relative(std::string_view text, std::string_view rel,
                                    std::int64_t now_utc_ns) {
  // rel: a sign, then NUMBER UNIT parts.
  const bool negative = rel[0] == '-';
  std::size_t i = 1;
  if (i >= rel.size()) return bad(text, "a sign without an amount (e.g. -15m)");
  std::int64_t total_s = 0;
  while (i < rel.size()) {
    std::int64_t n = 0;
    const std::size_t start = i;
    while (i < rel.size() && rel[i] >= '0' && rel[i] <= '9') {
      if (n > 1'000'000'000) return bad(text, "the amount is too large");
      n = n * 10 + (rel[i] - '0');
      ++i;
    }
    if (i == start) return bad(text, fmt::format("expected a number at '{}'", rel.substr(i)));
    if (i >= rel.size())
      return bad(text, fmt::format("the amount {} has no unit (s, m, h, d, w)", n));
    std::int64_t unit_s = 0;
    switch (rel[i]) {
      case 's':
        unit_s = 1;
        break;
      case 'm':
        unit_s = 60;
        break;
      case 'h':
        unit_s = 3600;
        break;
      case 'd':
        unit_s = 86'400;
        break;
      case 'w':
        unit_s = 7 * 86'400;
        break;
      default:
        return bad(text, fmt::format("unknown unit '{}' (s, m, h, d, w)", rel[i]));
    }
    ++i;
    total_s += n * unit_s;
    if (total_s > 100LL * 366 * 86'400) return bad(text, "more than 100 years");
  }
  const std::int64_t d_ns = total_s * kNsPerS;
  return negative ? now_utc_ns - d_ns : now_utc_ns + d_ns;
}

// The local time (TZ) of a civil time as UTC seconds; mktime picks daylight saving time or
// not by the zone's rules (tm_isdst = -1).
std::optional<std::int64_t> local_to_utc_s(const Civil& c) {
  std::tm tm{};
  tm.tm_year = c.year - 1900;
  tm.tm_mon = static_cast<int>(c.month) - 1;
  tm.tm_mday = static_cast<int>(c.day);
  tm.tm_hour = c.hour;
  tm.tm_min = c.minute;
  tm.tm_sec = c.second;
  tm.tm_isdst = -1;
  errno = 0;
  const std::time_t t = std::mktime(&tm);
  if (t == static_cast<std::time_t>(-1) && errno != 0) return std::nullopt;
  return static_cast<std::int64_t>(t);
}

Result<std::int64_t> parse_absolute(std::string_view text, bool local) {
  Scan sc{text};
  Civil c;
  const auto y = sc.digits(4);
  if (!y) return bad(text, "not a date: expected YYYY-MM-DD at the start");
  if (!sc.eat('-')) return bad(text, "expected '-' after the year");
  const auto mo = sc.digits(2);
  if (!mo || !sc.eat('-')) return bad(text, "expected the month as MM- after the year");
  const auto d = sc.digits(2);
  if (!d) return bad(text, "expected the day as DD");
  c.year = *y;
  c.month = static_cast<unsigned>(*mo);
  c.day = static_cast<unsigned>(*d);
  if (c.month < 1 || c.month > 12) return bad(text, fmt::format("month {} is not 1..12", *mo));
  const chr::year_month_day ymd{chr::year{c.year}, chr::month{c.month}, chr::day{c.day}};
  if (!ymd.ok()) {
    return bad(text, fmt::format("{:04}-{:02} has no day {}", c.year, c.month, c.day));
  }
  bool has_time = false;
  if (sc.eat('T') || sc.eat('t') || sc.eat(' ')) {
    has_time = true;
    const auto h = sc.digits(2);
    if (!h || !sc.eat(':')) return bad(text, "expected the time as HH:MM after the date");
    const auto mi = sc.digits(2);
    if (!mi) return bad(text, "expected the minutes as MM");
    c.hour = *h;
    c.minute = *mi;
    if (sc.eat(':')) {
      const auto s = sc.digits(2);
      if (!s) return bad(text, "expected the seconds as SS");
      c.second = *s;
      if (sc.eat('.') || sc.eat(',')) {
        std::int64_t scale = kNsPerS / 10;
        const std::size_t start = sc.i;
        while (!sc.done() && sc.peek() >= '0' && sc.peek() <= '9') {
          c.frac_ns += (sc.peek() - '0') * scale;
          scale /= 10;
          ++sc.i;
        }
        if (sc.i == start) return bad(text, "expected digits after the decimal point");
      }
    }
    if (c.hour > 23) return bad(text, fmt::format("hour {} is not 0..23", c.hour));
    if (c.minute > 59) return bad(text, fmt::format("minute {} is not 0..59", c.minute));
    if (c.second > 59) return bad(text, fmt::format("second {} is not 0..59", c.second));
  }
  // The zone: Z, +HH:MM, +HHMM, +HH, or none.
  std::optional<long> offset_s;
  if (sc.eat('Z') || sc.eat('z')) {
    offset_s = 0;
  } else if (sc.peek() == '+' || sc.peek() == '-') {
    if (!has_time) return bad(text, "an offset needs a time of day (2026-12-17T00:00+01:00)");
    const bool neg = sc.peek() == '-';
    ++sc.i;
    const auto oh = sc.digits(2);
    if (!oh) return bad(text, "expected the offset as +HH:MM");
    int om = 0;
    if (sc.eat(':')) {
      const auto m = sc.digits(2);
      if (!m) return bad(text, "expected the offset's minutes as MM");
      om = *m;
    } else if (!sc.done()) {
      const auto m = sc.digits(2);
      if (!m) return bad(text, "expected the offset as +HH:MM");
      om = *m;
    }
    if (*oh > 23 || om > 59) return bad(text, "the offset is not -23:59..+23:59");
    offset_s = (neg ? -1L : 1L) * (*oh * 3600L + om * 60L);
  }
  if (!sc.done()) return bad(text, fmt::format("unexpected '{}' at the end", text.substr(sc.i)));
  const chr::sys_days days{ymd};
  std::int64_t utc_s = 0;
  if (offset_s) {
    utc_s = days.time_since_epoch().count() * 86'400LL + c.hour * 3600LL + c.minute * 60LL +
            c.second - *offset_s;
  } else if (local) {
    const auto t = local_to_utc_s(c);
    if (!t) return bad(text, "not a time of the local zone");
    utc_s = *t;
  } else {
    utc_s =
        days.time_since_epoch().count() * 86'400LL + c.hour * 3600LL + c.minute * 60LL + c.second;
  }
  constexpr std::int64_t kMaxS = std::numeric_limits<std::int64_t>::max() / kNsPerS - 1;
  if (utc_s > kMaxS || utc_s < -kMaxS) return bad(text, "outside 1678..2262");
  return utc_s * kNsPerS + c.frac_ns;
}

}  // namespace

std::string format_rfc3339_utc_ms(std::int64_t utc_ns) {
  const Civil c = civil_utc(utc_ns);
  return fmt::format("{}.{:03}Z", date_time(c, 'T'), c.frac_ns / kNsPerMs);
}

std::string format_table_utc(std::int64_t utc_ns) {
  return date_time(civil_utc(utc_ns), ' ') + "Z";
}

std::string format_compact_utc(std::int64_t utc_ns) {
  const Civil c = civil_utc(utc_ns);
  return fmt::format("{:04}{:02}{:02}T{:02}{:02}{:02}Z", c.year, c.month, c.day, c.hour, c.minute,
                     c.second);
}

std::string format_local_with_offset(std::int64_t utc_ns) {
  const std::time_t t = static_cast<std::time_t>(floor_s(utc_ns));
  std::tm tm{};
  if (::localtime_r(&t, &tm) == nullptr) return format_table_utc(utc_ns);
  Civil c;
  c.year = tm.tm_year + 1900;
  c.month = static_cast<unsigned>(tm.tm_mon + 1);
  c.day = static_cast<unsigned>(tm.tm_mday);
  c.hour = tm.tm_hour;
  c.minute = tm.tm_min;
  c.second = tm.tm_sec;
  return date_time(c, ' ') + offset_text(tm.tm_gmtoff);
}

Result<std::int64_t> parse_time(std::string_view text, std::int64_t now_utc_ns, bool local) {
  if (text.empty()) return bad(text, "empty");
  if (text == "now") return now_utc_ns;
  if (text.substr(0, 3) == "now" && text.size() > 3 && (text[3] == '-' || text[3] == '+')) {
    return parse_relative(text, text.substr(3), now_utc_ns);
  }
  if (text[0] == '-' || text[0] == '+') return parse_relative(text, text, now_utc_ns);
  return parse_absolute(text, local);
}

Result<std::int64_t> parse_timestamp(std::string_view text) {
  if (text.empty()) return bad(text, "empty");
  return parse_absolute(text, false);
}

}  // namespace plumb
