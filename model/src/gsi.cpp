// SPDX-License-Identifier: Apache-2.0
// Leica GSI-8 / GSI-16 parser: word slicing, per-word units, blocks to Observations
// (gsi.hpp; every rule and constant from docs/gsi.md).
#include "plumb/model/gsi.hpp"

#include <cctype>
#include <cmath>
#include <cstdint>
#include <map>

#include "plumb/units.hpp"

namespace plumb::model {
namespace {

constexpr double kMetrePerFoot = 0.3048;       // docs/gsi.md "Feet": parsers use 0.3048 m
constexpr double kDegPerMil = 360.0 / 6400.0;  // docs/gsi.md unit code 5: 6400 mil
constexpr char kEtx = '\x03';                  // docs/gsi.md pitfalls: ETX

enum class Kind { other, point_id, angle, length, ppm_mm, time };

Kind kind_of(int wi) {
  switch (wi) {
    case 11:
      return Kind::point_id;
    case 21:
    case 22:
      return Kind::angle;  // Hz, V (zenith angle)
    case 31:
    case 32:
    case 33:
    case 58:
    case 87:
    case 88:
    case 81:
    case 82:
    case 83:
    case 84:
    case 85:
    case 86:
      return Kind::length;
    case 51:
      return Kind::ppm_mm;
    case 17:
    case 19:
    case 560:
    case 561:
    case 562:
      return Kind::time;
    default:
      return Kind::other;
  }
}

bool is_digit(char c) { return c >= '0' && c <= '9'; }

struct Word {
  int wi = 0;
  std::size_t number = 0;   // 1-based word number in the line
  std::size_t col = 0;      // 0-based column of the word in the body
  bool short_info = false;  // information positions missing (docs/gsi.md pitfalls)
  std::string_view info;    // positions 3-6 (2-digit WI) or 4-6 (3-digit WI)
  char unit = '.';          // position 6
  char sign = '+';
  std::string_view data;
};

struct Value {
  bool placeholder = false;
  double v = 0.0;
};

class LineParser {
 public:
  LineParser(std::size_t line, std::string_view body, std::size_t col0)
      : line_(line), body_(body), col0_(col0) {}

  bool dms_carried = false;  // a DMS value with seconds 60.0 was carried (docs/gsi.md)

  std::string where(std::size_t word, int wi) const {
    std::string s = "line " + std::to_string(line_) + ", word " + std::to_string(word);
    if (wi > 0) s += " (WI " + std::to_string(wi) + ")";
    return s + ": ";
  }
  std::string where_col(std::size_t word, std::size_t col_in_body) const {
    return "line " + std::to_string(line_) + ", word " + std::to_string(word) + ", column " +
           std::to_string(col0_ + col_in_body + 1) + ": ";
  }

  Result<Value> integer_data(const Word& w, long long* out_int) const {
    bool any_dash = false;
    for (char c : w.data) {
      if (c == '-')
        any_dash = true;
      else if (c == '.') {  // not valid GSI (docs/gsi.md "Real-file pitfalls")
        return fail(Errc::parse_error, where(w.number, w.wi) + "decimal point inside numeric " +
                                           "data '" + std::string(w.data) + "' (not valid GSI)");
      } else if (c != '0' && !is_digit(c)) {
        return fail(Errc::parse_error,
                    where(w.number, w.wi) + "non-numeric data '" + std::string(w.data) + "'");
      }
    }
    if (any_dash) {
      // '-----' placeholder (docs/gsi.md pitfalls): only dashes after the zero padding.
      for (char c : w.data)
        if (c != '-' && c != '0')
          return fail(Errc::parse_error,
                      where(w.number, w.wi) + "non-numeric data '" + std::string(w.data) + "'");
      return Value{true, 0.0};
    }
    long long v = 0;
    for (char c : w.data) v = v * 10 + (c - '0');  // at most 16 digits: fits in int64
    *out_int = w.sign == '-' ? -v : v;
    return Value{false, 0.0};
  }

  // Angle words: unit codes 2, 3, 4, 5 (docs/gsi.md "Unit codes").
  Result<Value> angle(const Word& w) {
    long long iv = 0;
    auto r = integer_data(w, &iv);
    if (!r || r->placeholder) return r;
    const long long a = iv < 0 ? -iv : iv;
    const double sign = iv < 0 ? -1.0 : 1.0;
    double deg = 0;
    switch (w.unit) {
      case '2':
        deg = units::gon_to_deg(static_cast<double>(a) / 1e5);
        break;  // 3/5 gon
      case '3':
        deg = static_cast<double>(a) / 1e5;
        break;     // 3/5 deg
      case '4': {  // DDD.MMSSs, last digit tenths of a second; integer arithmetic
        long long d = a / 100000;
        const long long rest = a % 100000;
        long long mm = rest / 1000, ss10 = rest % 1000;
        if (mm < 60 && ss10 == 600) {  // seconds rounded up to 60.0: carry (docs/gsi.md)
          ss10 = 0;
          if (++mm == 60) {
            mm = 0;
            ++d;
          }
          dms_carried = true;
        }
        if (mm >= 60 || ss10 >= 600)
          return fail(Errc::parse_error, where(w.number, w.wi) + "sexagesimal value '" +
                                             std::string(w.data) +
                                             "' has minutes or seconds >= 60");
        deg = static_cast<double>(d) + static_cast<double>(mm) / 60.0 +
              static_cast<double>(ss10) / 36000.0;
        break;
      }
      case '5':
        deg = static_cast<double>(a) / 1e4 * kDegPerMil;
        break;  // 4/4 mil
      default:
        return fail(Errc::parse_error, where(w.number, w.wi) + "unit code '" +
                                           std::string(1, w.unit) +
                                           "' is not an angle unit (2, 3, 4 or 5)");
    }
    return Value{false, sign * deg};
  }

  // Length words: unit codes 0, 1, 6, 7, 8, in metres (docs/gsi.md "Unit codes").
  Result<Value> length(const Word& w) const {
    long long iv = 0;
    auto r = integer_data(w, &iv);
    if (!r || r->placeholder) return r;
    const double v = static_cast<double>(iv);
    switch (w.unit) {
      case '0':
        return Value{false, v / 1e3};  // m, last digit 1 mm
      case '1':
        return Value{false, v / 1e3 * kMetrePerFoot};  // ft, 1/1000 ft
      case '6':
        return Value{false, v / 1e4};  // m, 0.1 mm
      case '7':
        return Value{false, v / 1e4 * kMetrePerFoot};  // ft, 0.0001 ft
      case '8':
        return Value{false, v / 1e5};  // m, 0.01 mm
      default:
        return fail(Errc::parse_error, where(w.number, w.wi) + "unit code '" +
                                           std::string(1, w.unit) +
                                           "' is not a length unit (0, 1, 6, 7 or 8)");
    }
  }

  // Splits the body into words on runs of blanks; each word is decoded by its own length
  // (docs/gsi.md "Words"). A word that cannot be read at all is an error here; a word that
  // reads but is short (information positions missing) is marked `short_info`.
  Result<std::vector<Word>> words(bool* gsi16) const {
    std::string_view b = body_;
    std::vector<Word> out;
    std::size_t i = 0;
    *gsi16 = false;
    while (i < b.size()) {
      while (i < b.size() && (b[i] == ' ' || b[i] == '\t')) ++i;
      if (i >= b.size()) break;
      const std::size_t start = i;
      while (i < b.size() && b[i] != ' ' && b[i] != '\t') ++i;
      const std::string_view w = b.substr(start, i - start);
      Word word;
      word.number = out.size() + 1;
      word.col = start;
      if (w.size() < 2 || !is_digit(w[0]) || !is_digit(w[1]))
        return fail(Errc::parse_error, where_col(word.number, start) + "word index '" +
                                           std::string(w.substr(0, 2)) + "' is not numeric");
      if (w.size() > 24)
        return fail(Errc::parse_error, where_col(word.number, start) + "word of " +
                                           std::to_string(w.size()) +
                                           " characters, more than 24: no blank between words");
      const int two = (w[0] - '0') * 10 + (w[1] - '0');
      const bool block_no = two == 11 || two == 41;  // positions 3-6 hold the block number
      const bool three = !block_no && w.size() > 2 && is_digit(w[2]);
      word.wi = three ? two * 10 + (w[2] - '0') : two;
      const std::size_t info_start = three ? 3 : 2;
      std::size_t sign = std::string_view::npos;
      for (std::size_t k = info_start; k < std::min<std::size_t>(w.size(), 7); ++k)
        if (w[k] == '+' || w[k] == '-') {
          sign = k;
          break;
        }
      if (sign == std::string_view::npos)
        return fail(Errc::parse_error, where_col(word.number, start + 6) +
                                           "expected '+' or '-' at position 7, got '" +
                                           std::string(1, w.size() > 6 ? w[6] : ' ') + "'");
      word.info = w.substr(info_start, sign - info_start);
      word.short_info = sign != 6;
      word.unit = word.short_info ? '.' : w[5];
      word.sign = w[sign];
      word.data = w.substr(sign + 1);
      if (word.data.size() != 8 && word.data.size() != 16)
        return fail(Errc::parse_error, where_col(word.number, start + sign + 1) +
                                           "incomplete word: data of " +
                                           std::to_string(word.data.size()) +
                                           " characters, expected 8 (GSI-8) or 16 (GSI-16)");
      if (word.data.size() == 16) *gsi16 = true;
      for (char c : word.data)
        if (!std::isprint(static_cast<unsigned char>(c)))
          return fail(Errc::parse_error, where(word.number, word.wi) + "blank or control " +
                                             "character inside the data field");
      out.push_back(word);
    }
    return out;
  }

 private:
  std::size_t line_;
  std::string_view body_;
  std::size_t col0_;  // column offset of body_ in the raw line (0-based)
};

std::string strip_id(std::string_view data) {
  std::size_t i = 0;
  while (i + 1 < data.size() && data[i] == '0') ++i;  // an id of 0 stays "0"
  return std::string(data.substr(i));
}

// Days since 1970-01-01 of a civil date (proleptic Gregorian; H. Hinnant's days_from_civil).
std::int64_t days_from_civil(std::int64_t y, unsigned m, unsigned d) {
  y -= m <= 2;
  const std::int64_t era = (y >= 0 ? y : y - 399) / 400;
  const auto yoe = static_cast<unsigned>(y - era * 400);
  const unsigned doy = (153 * (m + (m > 2 ? -3 : 9)) + 2) / 5 + d - 1;
  const unsigned doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
  return era * 146097 + static_cast<std::int64_t>(doe) - 719468;
}

// State carried from block to block.
struct FileState {
  std::size_t setup = 0;
  bool setup_has_observations = false;
  bool any_station = false;
  bool dms_warned = false;
  bool no_year_warned = false;
  // Date from the latest date word (docs/gsi.md "Block times").
  std::optional<int> day, month, year;
};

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

// One block (a line) into an observation, a skip reason, or nothing (non-polar block).
Status parse_block(std::size_t line_no, std::string_view raw_line, GsiImport* out, FileState* st) {
  // Column offset of the body: leading blanks, then an optional '*'.
  std::size_t start = 0;
  while (start < raw_line.size() && raw_line[start] == ' ') ++start;
  std::size_t end = raw_line.size();
  while (end > start && (raw_line[end - 1] == ' ' || raw_line[end - 1] == '\t')) --end;
  if (start < end && raw_line[start] == '*') ++start;
  LineParser lp(line_no, raw_line.substr(start, end - start), start);
  bool gsi16 = false;
  auto words_r = lp.words(&gsi16);
  if (!words_r) {
    // A block that cannot be split into words: fatal only when it looks like a measurement.
    const std::string_view body = raw_line.substr(start, end - start);
    // Any "21." / "22." / "31." / "32." not preceded by a digit: a measurement word.
    bool measurement = false;
    for (std::size_t k = 0; k + 3 <= body.size(); ++k) {
      const std::string_view t = body.substr(k, 3);
      if ((k == 0 || !is_digit(body[k - 1])) &&
          (t == "21." || t == "22." || t == "31." || t == "32."))
        measurement = true;
    }
    if (measurement) return unexpected(words_r.error());
    out->warnings.push_back({line_no, "block skipped: " + words_r.error().message});
    ++out->blocks;
    ++out->other_blocks;
    return {};
  }
  std::vector<Word> words = std::move(*words_r);
  ++out->blocks;

  bool polar = false;
  for (const Word& w : words)
    if (w.wi == 21 || w.wi == 22) polar = true;

  // Words without a unit (short information field): errors where a unit is needed.
  std::vector<Word> kept;
  for (const Word& w : words) {
    if (w.short_info && w.wi != 11 && kind_of(w.wi) != Kind::other && kind_of(w.wi) != Kind::time) {
      const std::string msg = lp.where(w.number, w.wi) + "word shorter than its fixed width " +
                              "(information positions missing, no unit)";
      if (polar) return fail(Errc::parse_error, msg);
      out->warnings.push_back({line_no, msg + "; word ignored"});
      continue;
    }
    kept.push_back(w);
  }

  std::map<int, const Word*> seen;
  for (const Word& w : kept) {
    if (kind_of(w.wi) == Kind::other) continue;
    if (!seen.emplace(w.wi, &w).second) {
      const std::string msg = lp.where(w.number, w.wi) + "WI repeated in one block";
      if (polar) return fail(Errc::parse_error, msg);
      out->warnings.push_back({line_no, msg + "; the first is used"});
    }
    if (kind_of(w.wi) == Kind::time) out->has_time_words = true;
  }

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
  std::optional<std::int64_t> block_utc_ns;
  if (hh && st->day && st->month) {
    if (!st->year && !st->no_year_warned) {
      out->warnings.push_back({line_no,
                               "block times without a year (no WI 17 or 562): read "
                               "as 1970, usable only relative to each other"});
      st->no_year_warned = true;
    }
    const std::int64_t days =
        days_from_civil(st->year.value_or(1970), static_cast<unsigned>(*st->month),
                        static_cast<unsigned>(*st->day));
    block_utc_ns = ((days * 24 + *hh) * 60 + *mi) * 60'000'000'000LL +
                   static_cast<std::int64_t>(*ss) * 1'000'000'000LL;
  }

  GsiObservation g;
  g.line = line_no;
  g.gsi16 = gsi16;
  std::optional<double> hz, v, sd, hd;
  std::string missing;
  // A word this block does not need is decoded leniently: an error becomes a warning.
  auto optional_word = [&](const Error& e) {
    out->warnings.push_back({line_no, e.message + "; word ignored"});
  };
  for (const auto& [wi, wp] : seen) {
    const Word& w = *wp;
    switch (kind_of(wi)) {
      case Kind::point_id: {
        g.observation.prism = strip_id(w.data);
        if (w.info != "....") {
          bool numeric = w.info.size() == 4;
          for (char c : w.info)
            if (!is_digit(c)) numeric = false;
          if (!numeric) {
            const std::string msg = lp.where(w.number, wi) + "block number '" +
                                    std::string(w.info) + "' is not numeric";
            if (polar) return fail(Errc::parse_error, msg);
            out->warnings.push_back({line_no, msg});
            break;
          }
          g.block_number = std::stoi(std::string(w.info));
        }
        break;
      }
      case Kind::angle: {
        auto a = lp.angle(w);
        if (!a) return unexpected(a.error());
        if (a->placeholder) {
          missing += (missing.empty() ? "" : ", ") + std::string(wi == 21 ? "Hz" : "V") + " (WI " +
                     std::to_string(wi) + ") is a placeholder";
          break;
        }
        if (a->v < 0 || a->v > 360.0)
          return fail(Errc::parse_error, lp.where(w.number, wi) + "angle outside [0, 360] deg");
        (wi == 21 ? hz : v) = a->v;
        break;
      }
      case Kind::length: {
        auto l = lp.length(w);
        if (!l) {
          if (polar) return unexpected(l.error());
          optional_word(l.error());
          break;
        }
        if (l->placeholder) break;  // optional words: a placeholder is simply absent
        if (wi == 31) sd = l->v;
        if (wi == 32) hd = l->v;
        if (wi == 87) g.reflector_height_m = l->v;
        if (wi == 88) g.instrument_height_m = l->v;
        if (wi == 58) g.prism_constant_mm = units::m_to_mm(l->v);
        break;
      }
      case Kind::ppm_mm: {
        // Two signed values: ppm then mm, split at the inner sign (docs/gsi.md "WI 51").
        const std::string_view d = w.data;
        const std::size_t inner = d.find_first_of("+-");
        auto all_digits = [](std::string_view s) {
          if (s.empty()) return false;
          for (char c : s)
            if (!is_digit(c)) return false;
          return true;
        };
        if (inner == std::string_view::npos || !all_digits(d.substr(0, inner)) ||
            !all_digits(d.substr(inner + 1))) {
          const std::string msg = lp.where(w.number, wi) + "expected ppm and mm as " +
                                  "'+PPPP+MMM', got '" + std::string(w.data) + "'";
          if (!polar) {
            out->warnings.push_back({line_no, msg + "; word ignored"});
            break;
          }
          return fail(Errc::parse_error, msg);
        }
        const double ppm = std::stod(std::string(d.substr(0, inner)));
        const double mm = std::stod(std::string(d.substr(inner + 1)));
        g.ppm = w.sign == '-' ? -ppm : ppm;
        g.addition_constant_mm = d[inner] == '-' ? -mm : mm;
        break;
      }
      case Kind::time:
      case Kind::other:
        break;
    }
  }
  if (lp.dms_carried && !st->dms_warned) {
    out->warnings.push_back({line_no,
                             "DMS seconds rounded up to 60.0 (e.g. 090°18'60.0\"); "
                             "carried into the minutes (warned once per file)"});
    st->dms_warned = true;
  }
  if (!polar) {  // station, code, remark or other non-polar block
    ++out->other_blocks;
    bool station = false;  // docs/gsi.md §5: WI 16 or 84-86, 88 without angles
    for (const Word& w : words)
      if (w.wi == 16 || w.wi == 84 || w.wi == 85 || w.wi == 86 || w.wi == 88) station = true;
    if (station) {
      if (st->setup_has_observations) {
        ++st->setup;
        st->setup_has_observations = false;
      }
      st->any_station = true;
    }
    return {};
  }
  if (!hz && missing.find("Hz") == std::string::npos)
    missing += (missing.empty() ? "" : ", ") + std::string("no Hz (WI 21)");
  if (!v && missing.find("V (") == std::string::npos)
    missing += (missing.empty() ? "" : ", ") + std::string("no V (WI 22)");
  if (g.observation.prism.empty())
    missing += (missing.empty() ? "" : ", ") + std::string("no point id (WI 11)");
  if (!sd && v && hd) {
    const double sin_z = std::sin(units::deg_to_rad(*v));
    if (std::fabs(sin_z) > 1e-3) {  // s = HD / sin z, not for near-vertical sights
      sd = *hd / std::fabs(sin_z);
      g.distance_from_horizontal = true;
    }
  }
  if (!sd)
    missing += (missing.empty() ? "" : ", ") + std::string("no slope distance (WI 31)");
  else if (!(*sd > 0))
    missing +=
        (missing.empty() ? "" : ", ") + std::string("distance <= 0 (an angle-only pointing)");
  if (!missing.empty()) {
    out->skipped.push_back({line_no, missing});
    return {};
  }
  g.observation.hz_deg = units::wrap_360_deg(*hz);  // 400 gon == 0
  g.observation.v_deg = *v;
  if (!(*v < 360.0))
    return fail(Errc::parse_error, "line " + std::to_string(line_no) + ": V of 360 deg");
  g.observation.s_m = *sd;
  g.observation.utc_ns = block_utc_ns;
  g.face_two = *v > 180.0;  // docs/gsi.md "Faces": face II has V > 180 deg (200 gon)
  g.setup = st->setup;
  st->setup_has_observations = true;
  out->observations.push_back(std::move(g));
  return {};
}

}  // namespace

Result<GsiImport> parse_gsi(std::string_view text) {
  GsiImport out;
  FileState st;
  std::size_t line_no = 1;
  std::size_t i = 0;
  std::string line;
  while (i <= text.size()) {
    // Lines end in CR, LF or CRLF (docs/gsi.md pitfalls); ETX characters are dropped.
    line.clear();
    while (i < text.size() && text[i] != '\r' && text[i] != '\n') {
      if (text[i] != kEtx && text[i] != '\x1a') line.push_back(text[i]);  // ETX, Ctrl-Z (EOF)
      ++i;
    }
    std::string_view l = line;
    std::size_t first = 0;
    while (first < l.size() && (l[first] == ' ' || l[first] == '\t')) ++first;
    const bool blank = first == l.size();
    if (!blank && l[first] != '!') {
      auto r = parse_block(line_no, l, &out, &st);
      if (!r) return unexpected(r.error());
    }
    if (i >= text.size()) break;
    if (text[i] == '\r' && i + 1 < text.size() && text[i + 1] == '\n') ++i;
    ++i;
    ++line_no;
  }
  out.setups = out.observations.empty() ? (st.any_station ? 1 : 0) : st.setup + 1;
  out.times_decoded = !out.observations.empty();
  for (const auto& g : out.observations)
    if (!g.observation.utc_ns) out.times_decoded = false;
  return out;
}

std::vector<Observation> observations_of(const GsiImport& gsi) {
  std::vector<Observation> out;
  out.reserve(gsi.observations.size());
  for (const auto& g : gsi.observations) out.push_back(g.observation);
  return out;
}

Status assign_pointing_times(GsiImport& gsi, std::span<const std::int64_t> utc_ns) {
  if (utc_ns.size() != gsi.observations.size())
    return fail(Errc::invalid_argument,
                "pointing times: " + std::to_string(utc_ns.size()) + " times for " +
                    std::to_string(gsi.observations.size()) + " GSI observations");
  for (std::size_t k = 0; k < utc_ns.size(); ++k)
    gsi.observations[k].observation.utc_ns = utc_ns[k];
  gsi.times_from_external_source = true;
  return {};
}

}  // namespace plumb::model
