// SPDX-License-Identifier: Apache-2.0
// Where `calib rollback` goes (docs/storage.md "Calibration rollback history"): the
// activations of a sensor, replayed as an undo stack, give the calibration one step back, or
// check an explicit target (--to ID, --to none = the identity, calibration 0).
//
// Replay, oldest first: an activation that is not a rollback (an apply, a restore) drops the
// stack above the current position and pushes its calibration (as an editor's undo does after
// an edit); a rollback row (reason "rollback...") to calibration X moves the position to the
// nearest entry below it holding X, else to the nearest above it (a --to forward, or an old
// toggling rollback), or to "none" (before the stack) for 0; an X the stack does not hold (a
// calibration undone and replaced) is pushed like an apply. A plain rollback moves one entry
// down; below the first entry there is nothing (--to none returns to the identity).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "plumb/result.hpp"
#include "plumb/storage/types.hpp"

namespace plumb::storage {

// Activation rows written by a rollback carry a reason starting with this word.
inline constexpr std::string_view kRollbackReason = "rollback";

struct RollbackPlan {
  std::int64_t target_id = 0;  // the calibration to activate (0: none, the identity)
  std::string reason;          // for its activation row: "rollback", "rollback to 7", ...
};

// activations: the sensor's rows, oldest first. to: nullopt = one step back; 0 = none; else
// a calibration id (the caller checks that it is one of the sensor's). An error says why there
// is no step back.
Result<RollbackPlan> plan_rollback(const std::vector<CalibrationActivation>& activations,
                                   std::optional<std::int64_t> to);

}  // namespace plumb::storage
