// SPDX-License-Identifier: Apache-2.0
// Internal to plumbd's runtime (runtime.cpp, runtime_reload.cpp, runtime_calibrations.cpp,
// runtime_health.cpp): the helpers they share.
#pragma once

#include <cstdint>
#include <string>

#include "plumb/config/config.hpp"
#include "plumb/storage/types.hpp"

namespace plumb::daemon::runtime_detail {

// An event stamped now.
storage::Event make_event(storage::EventKind kind, std::string sensor, std::string detail);
// A sensor's configuration section as compact JSON (stored as its sensor info).
std::string sensor_config_json(const config::Sensor& s);
// write_bytes of /proc/self/io (proc(5)): bytes this process caused to be sent to the
// storage layer (page-cache pages it dirtied), all threads; 0 when unreadable.
std::uint64_t proc_write_bytes();

}  // namespace plumb::daemon::runtime_detail
