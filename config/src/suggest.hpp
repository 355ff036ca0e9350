// SPDX-License-Identifier: Apache-2.0
// "Did you mean ...?" for a misspelt configuration key or word: the nearest known one by
// edit distance (Levenshtein: insertions, deletions, substitutions; a transposition of two
// neighbours counts as one edit, Damerau's optimal string alignment).
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace plumb::config::detail {

// The edit distance between a and b (ASCII case-insensitive).
std::size_t edit_distance(std::string_view a, std::string_view b);

// The candidate nearest `word` when close enough to be a typo: at most 1 edit for words of
// up to 5 characters, 2 up to 10, else 3. Ties: the first candidate.
std::optional<std::string> nearest(std::string_view word,
                                   const std::vector<std::string>& candidates);

// "; did you mean 'K'?" or "".
std::string did_you_mean(std::string_view word, const std::vector<std::string>& candidates);

}  // namespace plumb::config::detail
