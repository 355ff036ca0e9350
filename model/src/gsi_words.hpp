// SPDX-License-Identifier: Apache-2.0
// Internal to plumb::model's GSI parser (gsi.cpp): the word of a GSI block, its decoding
// by unit code (gsi_words.cpp) and the block's date and time (gsi_block_time.cpp). Every
// rule and constant is from docs/gsi.md.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "plumb/model/gsi.hpp"

namespace plumb::model::gsi_detail {

enum class Kind { other, point_id, angle, length, ppm_mm, time };

// The kind of a word index (WI): docs/gsi.md "Word indices".
Kind kind_of(int wi);

inline bool is_digit(char c) { return c >= '0' && c <= '9'; }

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

// One block's body: splits it into words and decodes their values; errors name the line,
// the word and its WI or column.
class LineParser {
 public:
  LineParser(std::size_t line, std::string_view body, std::size_t col0)
      : line_(line), body_(body), col0_(col0) {}

  bool dms_carried = false;  // a DMS value with seconds 60.0 was carried (docs/gsi.md)

  std::string where(std::size_t word, int wi) const;
  std::string where_col(std::size_t word, std::size_t col_in_body) const;

  // The data of a numeric word as an integer in *out_int, or a '-----' placeholder.
  Result<Value> integer_data(const Word& w, long long* out_int) const;
  // Angle words: unit codes 2, 3, 4, 5, in degrees (docs/gsi.md "Unit codes").
  Result<Value> angle(const Word& w);
  // Length words: unit codes 0, 1, 6, 7, 8, in metres (docs/gsi.md "Unit codes").
  Result<Value> length(const Word& w) const;
  // Splits the body into words on runs of blanks; each word is decoded by its own length
  // (docs/gsi.md "Words"). A word that cannot be read at all is an error here; a word that
  // reads but is short (information positions missing) is marked `short_info`.
  Result<std::vector<Word>> words(bool* gsi16) const;

 private:
  std::size_t line_;
  std::string_view body_;
  std::size_t col0_;  // column offset of body_ in the raw line (0-based)
};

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

// The block's words by WI (the first of a repeated WI).
using SeenWords = std::map<int, const Word*>;

// The block's time from its time words (WI 19, 560) and the date carried in *st (WI 17,
// 561, 562 update it): nullopt when the block has no time or no date. Words that do not
// decode are warnings in out->warnings (docs/gsi.md "Block times").
std::optional<std::int64_t> block_time_utc_ns(const SeenWords& seen, const LineParser& lp,
                                              std::size_t line_no, GsiImport* out, FileState* st);

}  // namespace plumb::model::gsi_detail
