// SPDX-License-Identifier: Apache-2.0
// plumbctl's text for status notes and reload outcomes (daemon_notes.hpp).
#include "daemon_notes.hpp"

#include <fmt/format.h>

#include <string>

#include "daemon_client.hpp"

namespace plumbctl {
namespace {

constexpr int kExitInput = 3;        // commands.hpp: malformed input (the configuration)
constexpr int kExitUnavailable = 5;  // commands.hpp: a device (bus) unavailable

// A member of o, or null when absent (operator[] of a const json must not miss).
const nlohmann::ordered_json& field(const nlohmann::ordered_json& o, const char* key) {
  static const nlohmann::ordered_json kNullJson;
  if (!o.is_object()) return kNullJson;
  const auto it = o.find(key);
  return it == o.end() ? kNullJson : *it;
}

std::string text_of(const nlohmann::ordered_json& o, const char* key) {
  const auto& v = field(o, key);
  return v.is_string() ? v.get<std::string>() : std::string();
}

std::string when(const nlohmann::ordered_json& o) {
  return o.contains("utc_ns") && o["utc_ns"].is_number_integer()
             ? format_local_time(o["utc_ns"].get<std::int64_t>())
             : std::string("-");
}

}  // namespace

void print_status_notes(const nlohmann::ordered_json& r) {
  if (const auto& ws = field(r, "warnings"); ws.is_array()) {
    for (const auto& w : ws) {
      if (w.is_string()) fmt::print("warning: {}\n", w.get<std::string>());
    }
  }
  const auto& l = field(r, "last_reload");
  if (!l.is_object()) return;
  if (l.value("applied", false)) {
    const std::string problem = text_of(l, "problem");
    fmt::print("last reload {}: applied {}{}\n", when(l), text_of(l, "config"),
               problem.empty() ? "" : " (" + problem + ")");
    return;
  }
  const auto& errors = field(l, "errors");
  const auto& first = field(l, "error");
  fmt::print("last reload {}: REFUSED, the running configuration stays; {}{}\n", when(l),
             first.is_object() ? text_of(first, "text") : std::string("invalid"),
             errors.is_array() && errors.size() > 1
                 ? fmt::format(" (and {} more: plumbd --check-config)", errors.size() - 1)
                 : "");
}

int print_reload_outcome(const nlohmann::ordered_json& r, bool json) {
  if (!r.contains("applied")) {  // a daemon before issue 13: {"reload": "requested"}
    if (json)
      fmt::print("{}\n", r.dump(2));
    else
      fmt::print("reload requested; 'plumbctl events --kind reload' shows when it happened\n");
    return 0;
  }
  const bool applied = r.value("applied", false);
  const std::string problem = text_of(r, "problem");
  if (json) {
    fmt::print("{}\n", r.dump(2));
  } else if (applied) {
    fmt::print("configuration reloaded from {}\n", text_of(r, "config"));
  }
  if (!applied) {
    fmt::print(stderr, "plumbctl: reload refused: {} is invalid; the running configuration stays\n",
               text_of(r, "config"));
    if (const auto& errors = field(r, "errors"); errors.is_array()) {
      for (const auto& e : errors) fmt::print(stderr, "{}\n", text_of(e, "text"));
    }
    return kExitInput;
  }
  if (!problem.empty()) {
    fmt::print(stderr, "plumbctl: reload applied with a problem: {}\n", problem);
    return kExitUnavailable;
  }
  return 0;
}

}  // namespace plumbctl
