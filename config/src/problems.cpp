// SPDX-License-Identifier: Apache-2.0
// The configuration's error collector (problems.hpp).
#include "problems.hpp"

#include <fmt/format.h>

#include <algorithm>

namespace plumb::config::detail {

void Problems::add(int line, std::string_view key, std::string_view what) {
  ConfigProblem p{file_, line, std::string(key), std::string(what)};
  const bool seen = std::any_of(items_.begin(), items_.end(), [&](const ConfigProblem& q) {
    return q.line == p.line && q.key == p.key && q.message == p.message;
  });
  if (!seen) items_.push_back(std::move(p));
}

bool Problems::misspelt(std::string_view section, std::string_view name) const {
  const std::string prefix = std::string(section) + ".";
  const std::string hint = "did you mean '" + std::string(name) + "'?";
  return std::any_of(items_.begin(), items_.end(), [&](const ConfigProblem& q) {
    return q.key.rfind(prefix, 0) == 0 && q.message.find(hint) != std::string::npos;
  });
}

ConfigError Problems::take() {
  ConfigError e;
  for (auto& p : items_) e.problems.push_back(p.text());
  e.items = std::move(items_);
  items_.clear();
  return e;
}

std::string_view toml_type_phrase(std::string_view type_name) {
  if (type_name == "integer") return "an integer";
  if (type_name == "array") return "an array";
  if (type_name == "string") return "a string";
  if (type_name == "floating-point number") return "a floating-point number";
  if (type_name == "boolean") return "a boolean";
  if (type_name == "table") return "a table";
  return "a date/time";
}

std::string driver_error_key(std::string_view message, bool has_options) {
  // "sensor S: Modbus address 300 outside 1..247", "sensor S: address 300 does not fit 1
  // byte(s)".
  if (message.find("address ") != std::string_view::npos) return "address";
  // "option K: 'V' is not an integer", "option K: 'V' is not one of ...".
  if (const auto p = message.find("option "); p != std::string_view::npos) {
    const auto start = p + 7;
    const auto end = message.find(':', start);
    if (end != std::string_view::npos && end > start &&
        message.substr(start, end - start).find(' ') == std::string_view::npos) {
      return fmt::format("options.{}", message.substr(start, end - start));
    }
  }
  // "unknown option 'K' for driver D; valid: ...".
  if (const auto p = message.find("unknown option '"); p != std::string_view::npos) {
    const auto start = p + 16;
    const auto end = message.find('\'', start);
    if (end != std::string_view::npos) {
      return fmt::format("options.{}", message.substr(start, end - start));
    }
  }
  return has_options ? "options" : "driver";
}

}  // namespace plumb::config::detail
