// SPDX-License-Identifier: Apache-2.0
// The words of a GSI block: the WI kinds, splitting a block into words, and decoding
// angles and lengths by their unit codes (gsi_words.hpp; docs/gsi.md).
#include "gsi_words.hpp"

#include <algorithm>
#include <cctype>

#include "plumb/units.hpp"

namespace plumb::model::gsi_detail {
namespace {

constexpr double kMetrePerFoot = 0.3048;       // docs/gsi.md "Feet": parsers use 0.3048 m
constexpr double kDegPerMil = 360.0 / 6400.0;  // docs/gsi.md unit code 5: 6400 mil

}  // namespace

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

std::string LineParser::where(std::size_t word, int wi) const {
  std::string s = "line " + std::to_string(line_) + ", word " + std::to_string(word);
  if (wi > 0) s += " (WI " + std::to_string(wi) + ")";
  return s + ": ";
}
std::string LineParser::where_col(std::size_t word, std::size_t col_in_body) const {
  return "line " + std::to_string(line_) + ", word " + std::to_string(word) + ", column " +
         std::to_string(col0_ + col_in_body + 1) + ": ";
}

Result<Value> LineParser::integer_data(const Word& w, long long* out_int) const {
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

Result<Value> LineParser::angle(const Word& w) {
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
                                           std::string(w.data) + "' has minutes or seconds >= 60");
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

Result<Value> LineParser::length(const Word& w) const {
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

Result<std::vector<Word>> LineParser::words(bool* gsi16) const {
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

}  // namespace plumb::model::gsi_detail
