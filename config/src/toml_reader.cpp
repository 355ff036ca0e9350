// SPDX-License-Identifier: Apache-2.0
// The generic TOML reader of plumbd's configuration (toml_reader.hpp).
#include "toml_reader.hpp"

#include <algorithm>
#include <cstdlib>

#include "plumb/drivers/presets.hpp"
#include "suggest.hpp"

namespace plumb::config::detail {

// Expands ${VAR} and ${VAR:-default} from the environment.
std::optional<std::string> expand_env(std::string_view in, std::string& error) {
  std::string out;
  std::size_t i = 0;
  while (i < in.size()) {
    if (in[i] == '$' && i + 1 < in.size() && in[i + 1] == '{') {
      const std::size_t close = in.find('}', i + 2);
      if (close == std::string_view::npos) {
        error = "unterminated ${...}";
        return std::nullopt;
      }
      std::string_view body = in.substr(i + 2, close - i - 2);
      std::optional<std::string_view> fallback;
      if (const auto d = body.find(":-"); d != std::string_view::npos) {
        fallback = body.substr(d + 2);
        body = body.substr(0, d);
      }
      const std::string name(body);
      const char* v = std::getenv(name.c_str());
      if (v != nullptr && *v != '\0') {
        out += v;
      } else if (fallback) {
        out += *fallback;
      } else {
        error =
            fmt::format("environment variable {} is not set (write ${{{}:-default}})", name, name);
        return std::nullopt;
      }
      i = close + 1;
    } else {
      out.push_back(in[i++]);
    }
  }
  return out;
}

std::map<std::string, int, std::less<>> TableReader::key_lines() const {
  std::map<std::string, int, std::less<>> out;
  for (auto&& [k, v] : table_) out[std::string(k.str())] = static_cast<int>(k.source().begin.line);
  return out;
}

void TableReader::string(std::string_view key, std::string& out, bool required) {
  const toml::node* n = get(key);
  if (n == nullptr) {
    if (required) missing(key, "a string");
    return;
  }
  if (const auto* s = n->as_string()) {
    std::string err;
    if (auto v = expand_env(s->get(), err)) {
      out = *v;
    } else {
      problems_.add(line_of(*n), key_path(key), err);
    }
  } else {
    wrong(*n, key, "a string");
  }
}

void TableReader::number(std::string_view key, double& out, double lo, double hi, bool required) {
  const toml::node* n = get(key);
  if (n == nullptr) {
    if (required) missing(key, fmt::format("a number in [{}, {}]", lo, hi));
    return;
  }
  double v = 0.0;
  if (const auto* f = n->as_floating_point()) {
    v = f->get();
  } else if (const auto* i = n->as_integer()) {
    v = static_cast<double>(i->get());
  } else {
    wrong(*n, key, fmt::format("a number in [{}, {}]", lo, hi));
    return;
  }
  if (!(v >= lo && v <= hi)) {
    problems_.add(line_of(*n), key_path(key),
                  fmt::format("expected a number in [{}, {}], got {}", lo, hi, v));
    return;
  }
  out = v;
}

void TableReader::boolean(std::string_view key, bool& out) {
  const toml::node* n = get(key);
  if (n == nullptr) return;
  if (const auto* b = n->as_boolean()) {
    out = b->get();
  } else {
    wrong(*n, key, "true or false");
  }
}

void TableReader::choice(std::string_view key, std::string& out,
                         std::span<const std::string_view> valid, bool required) {
  const toml::node* n = table_.get(key);
  std::string v = out;
  string(key, v, required);
  if (n == nullptr || !n->is_string()) return;
  if (std::find(valid.begin(), valid.end(), v) == valid.end()) {
    problems_.add(line_of(*n), key_path(key),
                  fmt::format("expected one of {}, got '{}'{}", drivers::join_names(valid), v,
                              detail::did_you_mean(v, {valid.begin(), valid.end()})));
    return;
  }
  out = v;
}

void TableReader::finish() {
  const std::vector<std::string> known(used_.begin(), used_.end());
  for (auto&& [k, v] : table_) {
    if (used_.count(std::string(k.str())) == 0) {
      problems_.add(static_cast<int>(k.source().begin.line), key_path(k.str()),
                    fmt::format("unknown key{}", detail::did_you_mean(k.str(), known)));
    }
  }
}

void TableReader::missing(std::string_view key, std::string_view what) {
  problems_.add(line(), key_path(key), fmt::format("missing; expected {}", what));
}

void TableReader::wrong(const toml::node& n, std::string_view key, std::string_view what) {
  problems_.add(
      line_of(n), key_path(key),
      fmt::format("expected {}, got {}", what, detail::toml_type_phrase(toml_type_name(n.type()))));
}

std::string_view TableReader::toml_type_name(toml::node_type t) {
  switch (t) {
    case toml::node_type::string:
      return "string";
    case toml::node_type::integer:
      return "integer";
    case toml::node_type::floating_point:
      return "floating-point number";
    case toml::node_type::boolean:
      return "boolean";
    case toml::node_type::array:
      return "array";
    case toml::node_type::table:
      return "table";
    default:
      return "date/time";
  }
}

}  // namespace plumb::config::detail
