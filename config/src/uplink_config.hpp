// SPDX-License-Identifier: Apache-2.0
// Reads the [uplink] table (uplink_config.cpp), called from settings_reader.cpp's read_sections.
#pragma once

#include <toml++/toml.h>

#include <functional>
#include <string>
#include <string_view>

#include "plumb/config/uplink.hpp"

namespace plumb::config {

// problem(line, key, what) for every invalid, unknown or missing key ("uplink.<key>").
void read_uplink(const toml::node& node, std::string_view tower_id, Uplink& out,
                 const std::function<void(int, std::string_view, std::string_view)>& problem);

}  // namespace plumb::config
