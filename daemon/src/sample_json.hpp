// SPDX-License-Identifier: Apache-2.0
// A stored or polled sample as the socket protocol's replies carry it (latest, watch,
// export; docs/protocol.md): the names of docs/conventions.md §7, times as utc_ns and
// RFC 3339 UTC. The daemon's adapter from storage::Sample to the protocol (plumb::protocol
// owns the rest of the vocabulary).
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "plumb/storage/types.hpp"

namespace plumb::daemon {

// The sample as a JSON object, to put into a reply as it is.
nlohmann::json sample_to_json(const storage::Sample& s);
// The same as JSON text (invalid UTF-8 replaced), for lines built from text (watch, export).
std::string sample_json(const storage::Sample& s);

}  // namespace plumb::daemon
