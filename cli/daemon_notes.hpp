// SPDX-License-Identifier: Apache-2.0
// plumbctl's text for the issue-13 parts of the daemon's replies: the access warnings and
// the last reload in `status`, and the outcome of `reload` (docs/protocol.md "reload").
#pragma once

#include <nlohmann/json.hpp>

namespace plumbctl {

// After the status summary: "warning: ..." per access warning, and "last reload: ...".
void print_status_notes(const nlohmann::ordered_json& status_result);

// The outcome of `reload` (the reply's result): applied -> 0; refused -> every FILE:LINE
// problem on stderr and 3 (the input is invalid); applied with a problem -> 5; a daemon that
// only says "requested" (before issue 13) -> 0. json: the result on stdout, same exit codes.
int print_reload_outcome(const nlohmann::ordered_json& result, bool json);

}  // namespace plumbctl
