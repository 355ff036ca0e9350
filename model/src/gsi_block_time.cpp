// SPDX-License-Identifier: Apache-2.0
// The time of a GSI block: date words (WI 17, 561, 562) carried from block to block and
// time words (WI 19, 560) of the block itself, to UTC ns (gsi_words.hpp; docs/gsi.md
// "Block times").
#include <chrono>

#include "gsi_words.hpp"

namespace plumb::model::gsi_detail {
namespace {

// The digits of a time/date word as an integer (its last `digits` digits); nullopt when the
// data is not all digits.
std::optional<long long> time_digits(const Word& w, int digits) {
  long long v = 0;
  for (char c : w.data) {
    if (!is_digit(c)) return std::nullopt;
    v = v * 10 + (c - '0');
  }
  long long mod = 1;
  for (int k = 0; k < digits; ++k) mod *= 10;
  return v % mod;
}

}  // namespace

std::optional<std::int64_t> block_time_utc_ns(const SeenWords& seen, const LineParser& lp,
                                              std::size_t line_no, GsiImport* out, FileState* st) {
  // Date and time words (docs/gsi.md "Block times").
  std::optional<int> hh, mi, ss;
  auto time_warn = [&](const Word& w, const std::string& what) {
    out->warnings.push_back({line_no, lp.where(w.number, w.wi) + what + " '" + std::string(w.data) +
                                          "': time not used"});
  };
  for (const auto& [wi, wp] : seen) {
    if (kind_of(wi) != Kind::time) continue;
    const Word& w = *wp;
    if (wi == 17) {  // DDMMYYYY
      auto v = time_digits(w, 8);
      const int dd = v ? static_cast<int>(*v / 1000000) : 0;
      const int mo = v ? static_cast<int>(*v / 10000 % 100) : 0;
      if (!v || dd < 1 || dd > 31 || mo < 1 || mo > 12) {
        time_warn(w, "date (DDMMYYYY) not valid");
        continue;
      }
      const int yr = static_cast<int>(*v % 10000);
      if (yr < 1970 || yr > 2199) {  // the range of int64 ns since 1970 (docs/gsi.md §6)
        time_warn(w, "year outside 1970-2199 in the date");
        continue;
      }
      st->day = dd;
      st->month = mo;
      st->year = yr;
    } else if (wi == 561) {  // DDMM
      auto v = time_digits(w, 4);
      const int dd = v ? static_cast<int>(*v / 100) : 0, mo = v ? static_cast<int>(*v % 100) : 0;
      if (!v || dd < 1 || dd > 31 || mo < 1 || mo > 12) {
        time_warn(w, "date (DDMM) not valid");
        continue;
      }
      st->day = dd;
      st->month = mo;
    } else if (wi == 562) {  // YYYY
      auto v = time_digits(w, 4);
      if (!v || *v < 1970 || *v > 2199) {  // the range of int64 ns since 1970
        time_warn(w, "year (1970-2199) not valid");
        continue;
      }
      st->year = static_cast<int>(*v);
    }
  }
  for (const auto& [wi, wp] : seen) {
    const Word& w = *wp;
    if (wi == 19) {  // MMDDhhmm (month, day, hours, minutes)
      auto v = time_digits(w, 8);
      const int mo = v ? static_cast<int>(*v / 1000000) : 0;
      const int dd = v ? static_cast<int>(*v / 10000 % 100) : 0;
      const int h = v ? static_cast<int>(*v / 100 % 100) : 0,
                m = v ? static_cast<int>(*v % 100) : 0;
      if (!v || mo < 1 || mo > 12 || dd < 1 || dd > 31 || h > 23 || m > 59) {
        time_warn(w, "time (MMDDhhmm) not valid");
        continue;
      }
      st->month = mo;
      st->day = dd;
      hh = h;
      mi = m;
      ss = 0;
    } else if (wi == 560) {  // hhmmss
      auto v = time_digits(w, 6);
      const int h = v ? static_cast<int>(*v / 10000) : 0;
      const int m = v ? static_cast<int>(*v / 100 % 100) : 0,
                s = v ? static_cast<int>(*v % 100) : 0;
      if (!v || h > 23 || m > 59 || s > 59) {
        time_warn(w, "time (hhmmss) not valid");
        continue;
      }
      hh = h;
      mi = m;
      ss = s;
    }
  }
  if (!hh || !st->day || !st->month) return std::nullopt;
  if (!st->year && !st->no_year_warned) {
    out->warnings.push_back({line_no,
                             "block times without a year (no WI 17 or 562): read "
                             "as 1970, usable only relative to each other"});
    st->no_year_warned = true;
  }
  // Proleptic Gregorian days since 1970-01-01 (std::chrono's civil calendar); the day and
  // month were range-checked above, a day past the month's end rolls into the next month.
  using namespace std::chrono;
  const sys_days date{year{st->year.value_or(1970)} / month{static_cast<unsigned>(*st->month)} /
                      std::chrono::day{static_cast<unsigned>(*st->day)}};
  const sys_seconds t = date + hours{*hh} + minutes{*mi} + seconds{*ss};
  return duration_cast<nanoseconds>(t.time_since_epoch()).count();
}

}  // namespace plumb::model::gsi_detail
