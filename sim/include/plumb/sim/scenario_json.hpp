// SPDX-License-Identifier: Apache-2.0
// Reading a plumbsim scenario file (JSON; the format is documented in sim/README.md).
#pragma once

#include <string>

#include "plumb/result.hpp"
#include "plumb/sim/scenario.hpp"

namespace plumb::sim {

// Parses scenario text; unknown keys are errors naming the key and its place.
Result<TowerSpec> parse_scenario(const std::string& json_text);
Result<TowerSpec> load_scenario(const std::string& path);

}  // namespace plumb::sim
