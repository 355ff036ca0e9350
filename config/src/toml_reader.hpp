// SPDX-License-Identifier: Apache-2.0
// The generic TOML reader of plumbd's configuration: typed, range-checked keys of one table,
// each problem reported as FILE:LINE: key 'K' (problems.hpp), unknown keys with a "did you
// mean", ${VAR} expansion in strings. Knows no section: the section readers use it
// (readers.hpp). Private to plumb::config.
#pragma once

#include <fmt/format.h>
#include <toml++/toml.h>

#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <set>
#include <span>
#include <string>
#include <string_view>

#include "problems.hpp"

namespace plumb::config::detail {

inline int line_of(const toml::node& n) { return static_cast<int>(n.source().begin.line); }

// Expands ${VAR} and ${VAR:-default} from the environment; nullopt with `error` set when a
// variable without default is unset or a ${ is not closed.
std::optional<std::string> expand_env(std::string_view in, std::string& error);

// Reads the keys of one table, remembering which were used, so unknown ones are reported.
class TableReader {
 public:
  TableReader(const toml::table& t, std::string prefix, Problems& p)
      : table_(t), prefix_(std::move(prefix)), problems_(p) {}

  [[nodiscard]] std::string key_path(std::string_view key) const {
    return prefix_.empty() ? std::string(key) : fmt::format("{}.{}", prefix_, key);
  }
  [[nodiscard]] int line() const { return line_of(table_); }
  [[nodiscard]] const std::string& prefix() const { return prefix_; }
  // Line of every key of this table (for cross-checks reported later).
  [[nodiscard]] std::map<std::string, int, std::less<>> key_lines() const;

  const toml::node* get(std::string_view key) {
    used_.insert(std::string(key));
    return table_.get(key);
  }

  bool has(std::string_view key) const { return table_.contains(key); }
  // The node of a key without marking it used (for messages).
  [[nodiscard]] const toml::node* peek(std::string_view key) const { return table_.get(key); }

  void string(std::string_view key, std::string& out, bool required = false);

  template <class Int>
  void integer(std::string_view key, Int& out, std::int64_t lo, std::int64_t hi,
               bool required = false) {
    const toml::node* n = get(key);
    if (n == nullptr) {
      if (required) missing(key, fmt::format("an integer in [{}, {}]", lo, hi));
      return;
    }
    const auto* i = n->as_integer();
    if (i == nullptr) {
      wrong(*n, key, fmt::format("an integer in [{}, {}]", lo, hi));
      return;
    }
    const std::int64_t v = i->get();
    if (v < lo || v > hi) {
      problems_.add(line_of(*n), key_path(key),
                    fmt::format("expected an integer in [{}, {}], got {}", lo, hi, v));
      return;
    }
    out = static_cast<Int>(v);
  }

  void number(std::string_view key, double& out, double lo, double hi, bool required = false);

  void boolean(std::string_view key, bool& out);

  // One of a fixed set of words.
  void choice(std::string_view key, std::string& out, std::span<const std::string_view> valid,
              bool required = false);

  // Reports keys this reader never asked for.
  // An unknown key near a known one (edit distance) says which it probably is.
  void finish();

  void missing(std::string_view key, std::string_view what);
  void wrong(const toml::node& n, std::string_view key, std::string_view what);

  static std::string_view toml_type_name(toml::node_type t);

 private:
  const toml::table& table_;
  std::string prefix_;
  Problems& problems_;
  std::set<std::string> used_;
};

// Iterates an array of tables ([[bus]]) with a reader per element.
template <class F>
void each_table(TableReader& root, std::string_view key, Problems& problems, F&& f) {
  const toml::node* n = root.get(key);
  if (n == nullptr) return;
  const auto* arr = n->as_array();
  if (arr == nullptr) {
    problems.add(line_of(*n), key, fmt::format("expected an array of tables ([[{}]])", key));
    return;
  }
  std::size_t idx = 0;
  for (const toml::node& el : *arr) {
    const auto* t = el.as_table();
    if (t == nullptr) {
      problems.add(line_of(el), fmt::format("{}[{}]", key, idx), "expected a table");
    } else {
      TableReader r(*t, fmt::format("{}[{}]", key, idx), problems);
      f(r, *t);
      r.finish();
    }
    ++idx;
  }
}

}  // namespace plumb::config::detail
