// SPDX-License-Identifier: Apache-2.0
// The [[alarm]] tables and the [alarms] hook settings of plumbd's configuration
// (docs/alarms.md "Configuration"). Private to plumb::config: config.cpp calls it.
#pragma once

#include <toml++/toml.h>

#include <string>
#include <vector>

#include "plumb/config/config.hpp"

namespace plumb::config::detail {

struct AlarmProblem {
  int line = 0;
  std::string key;  // "alarm[0].kind"; empty for a message about the file
  std::string what;
};

// The keys of the root table this reads: "alarm" and "alarms".
inline constexpr const char* kAlarmRootKeys[] = {"alarm", "alarms"};

// Reads root's [[alarm]] and [alarms] into c.alarms and c.alarm_hook, after the levels and
// sensors are read (they are checked against them).
void read_alarm_config(const toml::table& root, Config& c, std::vector<AlarmProblem>& problems);

}  // namespace plumb::config::detail
