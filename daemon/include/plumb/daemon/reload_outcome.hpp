// SPDX-License-Identifier: Apache-2.0
// The outcome of one configuration reload (SIGHUP or the socket's `reload`): applied or
// refused with every problem of the file. The socket answers `reload` with it once the reload
// is done, `status` shows the last one, and it is stored as a `reload` event
// (docs/protocol.md, "reload").
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "plumb/config/config.hpp"
#include "plumb/storage/types.hpp"

namespace plumb::daemon {

struct ReloadOutcome {
  std::int64_t utc_ns = 0;
  bool applied = false;  // the new configuration runs (maybe with a problem, below)
  std::string config;    // the file (or "<embedded default>")
  std::string problem;   // applied, but something failed (a bus the drivers reject)
  std::vector<config::ConfigProblem> errors;  // refused: every problem of the file
};

// Refused: `file` is invalid; the running configuration stays.
ReloadOutcome refused_reload(const std::string& file, const config::ConfigError& error,
                             std::int64_t utc_ns);

// {"utc_ns", "utc", "applied", "config", "problem", "error": first or null, "errors": [...]}
// with each error {file, line, key, message, text}.
std::string reload_outcome_json(const ReloadOutcome& outcome);

// The `reload` event of a refused reload ("refused: FILE:LINE: key 'K': ..."; the first
// problem and how many more). An applied reload's event is the runtime's ("config FILE").
storage::Event refused_reload_event(const ReloadOutcome& outcome);

}  // namespace plumb::daemon
