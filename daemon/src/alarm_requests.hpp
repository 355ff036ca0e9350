// SPDX-License-Identifier: Apache-2.0
// The socket methods of the alarms (docs/protocol.md, docs/alarms.md): `alarms`, answered on
// the loop from memory; `alarms.ack`, acknowledged on the loop and answered by a change-lane
// worker once the writer committed it; status's `alarms` counts. Private to plumb::daemon.
#pragma once

#include <atomic>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "plumb/daemon/peer_auth.hpp"
#include "plumb/protocol/protocol.hpp"
#include "request_handler.hpp"

namespace plumb::daemon {

class Runtime;

// `alarms`: every configured alarm with its state, value and limits.
std::string alarms_reply(const protocol::Request& r, Runtime& runtime);
// `alarms.ack` (change access), on the loop: acknowledges an active alarm in memory and gives
// its state row and event to the writer (one transaction, committed at once). The error reply,
// or nullopt with q.stored_status and q.alarm_row set for the worker.
std::optional<std::string> prepare_alarm_ack(SlowRequest& q, Runtime& runtime);
// Worker side: nullopt when q is not an alarms.ack; else the reply once the writer committed
// it (the alarm's row), storage_timeout after q.storage_wait, or storage_error.
std::optional<std::string> answer_alarm_ack(SlowRequest& q, const std::atomic<bool>& stopping);
// status's `alarms`: {configured, active, warn, alarm, acknowledged}.
nlohmann::json alarm_counts_json(Runtime& runtime);
// After tower.set_reference stored a new reference (worker side): the alarms against the
// reference use it from now on.
void alarm_reference_changed(const SlowRequest& q, storage::Reader* reader, Runtime& runtime);

}  // namespace plumb::daemon
