// SPDX-License-Identifier: Apache-2.0
// The outcome of a configuration reload, as JSON and as an event (reload_outcome.hpp).
#include "plumb/daemon/reload_outcome.hpp"

#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include "plumb/storage/reader.hpp"
#include "plumb/time.hpp"

namespace plumb::daemon {

using json = nlohmann::ordered_json;

ReloadOutcome refused_reload(const std::string& file, const config::ConfigError& error,
                             std::int64_t utc_ns) {
  ReloadOutcome o;
  o.utc_ns = utc_ns;
  o.applied = false;
  o.config = file;
  o.errors = error.items;
  if (o.errors.empty()) {  // not from a parse (kept for safety): the lines as messages
    for (const auto& p : error.problems) o.errors.push_back({file, 0, "", p});
  }
  return o;
}

std::string reload_outcome_json(const ReloadOutcome& o) {
  json errors = json::array();
  for (const auto& e : o.errors) {
    errors.push_back({{"file", e.file},
                      {"line", e.line},
                      {"key", e.key},
                      {"message", e.message},
                      {"text", e.text()}});
  }
  json j = {{"utc_ns", o.utc_ns},
            {"utc", storage::format_utc_ns(o.utc_ns)},
            {"applied", o.applied},
            {"config", o.config},
            {"problem", o.problem.empty() ? json(nullptr) : json(o.problem)},
            {"error", errors.empty() ? json(nullptr) : errors.front()},
            {"errors", errors}};
  return j.dump();
}

storage::Event refused_reload_event(const ReloadOutcome& o) {
  storage::Event e;
  e.time = now();
  e.kind = storage::EventKind::reload;
  const std::string first = o.errors.empty() ? std::string("invalid") : o.errors.front().text();
  e.detail = o.errors.size() > 1
                 ? fmt::format("refused: {} (and {} more problems)", first, o.errors.size() - 1)
                 : fmt::format("refused: {}", first);
  return e;
}

}  // namespace plumb::daemon
