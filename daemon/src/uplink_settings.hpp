// SPDX-License-Identifier: Apache-2.0
// Internal to the uplink service (uplink_service.cpp, uplink_settings.cpp).
#pragma once

#include <string>

#include "plumb/config/uplink.hpp"
#include "plumb/result.hpp"
#include "plumb/uplink/backoff.hpp"

namespace plumb::daemon {

// The reconnection back-off of [uplink] (reconnect_initial_s, reconnect_max_s,
// auth_retry_s), spread by the daemon's pid.
uplink::BackoffOptions backoff_options(const config::Uplink& u);

// The password from its file (or systemd credential): the first line, without its newline;
// empty when none is configured.
Result<std::string> read_password(const config::Uplink& u);

}  // namespace plumb::daemon
