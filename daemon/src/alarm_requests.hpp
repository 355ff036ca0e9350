// SPDX-License-Identifier: Apache-2.0
// The socket methods of the alarms (docs/protocol.md, docs/alarms.md): `alarms` and
// `alarms.ack`, answered on the loop from memory, and status's `alarms` counts. Private to
// plumb::daemon.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "plumb/daemon/peer_auth.hpp"
#include "plumb/protocol/protocol.hpp"
#include "request_handler.hpp"

namespace plumb::daemon {

class Runtime;

// `alarms`: every configured alarm with its state, value and limits.
std::string alarms_reply(const protocol::Request& r, Runtime& runtime);
// `alarms.ack` (change access): acknowledges an active alarm; stored (state and event in one
// transaction, committed at once) and announced like every change.
std::string alarms_ack_reply(const protocol::Request& r, const PeerCredentials& peer,
                             Runtime& runtime);
// status's `alarms`: {configured, active, warn, alarm, acknowledged}.
nlohmann::json alarm_counts_json(Runtime& runtime);
// After tower.set_reference stored a new reference (worker side): the alarms against the
// reference use it from now on.
void alarm_reference_changed(const SlowRequest& q, storage::Reader* reader, Runtime& runtime);

}  // namespace plumb::daemon
