// SPDX-License-Identifier: Apache-2.0
// The tower's change since a reference epoch over the socket (docs/conventions.md §5,
// docs/protocol.md "Tower reference epochs"): tower with "since", tower.history and
// tower.set_reference. Private to plumb::daemon. The loop side copies what the worker needs
// into the SlowRequest (and gives set_reference to the storage writer, in arrival order);
// the worker side answers from that and its lane's read connection only.
#pragma once

#include <atomic>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "plumb/daemon/pipeline.hpp"
#include "request_handler.hpp"

namespace plumb::daemon {

class Runtime;

// The methods of this file: tower with "since", tower.history, tower.set_reference.
bool is_tower_change_request(const protocol::Request& r) noexcept;

// The tower reply's fields for a snapshot (the tower method without "since"); `tower` gives
// the id and the height of the top (the profile's last point, docs/protocol.md).
nlohmann::json tower_snapshot_json(const TowerSnapshot& snap, const config::Tower& tower);

// Loop side: fills q (configuration, snapshot) and, for tower.set_reference, stores the
// snapshot it refers to (no time given) and gives the command to the writer. An error
// reply when the request cannot go on (no tower values yet).
std::optional<std::string> prepare_tower_change(SlowRequest& q, Runtime& runtime);

// Worker side: the answer of one of these requests (nullopt: not one of them).
std::optional<std::string> answer_tower_change(SlowRequest& q, storage::Reader* reader,
                                               const std::atomic<bool>& stopping);

}  // namespace plumb::daemon
