// SPDX-License-Identifier: Apache-2.0
// The calibration rollback history (rollback.hpp).
#include "plumb/storage/rollback.hpp"

#include <fmt/format.h>

namespace plumb::storage {
namespace {

struct Position {
  std::vector<std::int64_t> stack;  // calibrations, oldest first
  long at = -1;                     // index of the active entry; -1: none (the identity)
};

void push(Position& p, std::int64_t id) {
  p.stack.resize(static_cast<std::size_t>(p.at + 1));
  p.stack.push_back(id);
  p.at = static_cast<long>(p.stack.size()) - 1;
}

// Moves to the nearest entry below the position that holds id, else to the nearest above
// it (a --to forward: redo); false when the stack does not hold id.
bool move_to(Position& p, std::int64_t id) {
  for (long j = p.at - 1; j >= 0; --j) {
    if (p.stack[static_cast<std::size_t>(j)] == id) {
      p.at = j;
      return true;
    }
  }
  for (long j = p.at + 1; j < static_cast<long>(p.stack.size()); ++j) {
    if (p.stack[static_cast<std::size_t>(j)] == id) {
      p.at = j;
      return true;
    }
  }
  return false;
}

}  // namespace

Result<RollbackPlan> plan_rollback(const std::vector<CalibrationActivation>& activations,
                                   std::optional<std::int64_t> to) {
  Position p;
  for (const auto& a : activations) {
    const bool rollback = a.reason.rfind(kRollbackReason, 0) == 0;
    if (rollback && a.calibration_id == 0) {
      p.at = -1;
    } else if (!rollback || !move_to(p, a.calibration_id)) {
      push(p, a.calibration_id);
    }
  }
  const std::int64_t active = p.at >= 0 ? p.stack[static_cast<std::size_t>(p.at)] : 0;
  if (to) {
    if (*to == active) {
      return fail(Errc::invalid_argument,
                  *to == 0 ? std::string("no calibration is active already")
                           : fmt::format("calibration {} is active already", *to));
    }
    return RollbackPlan{
        *to, *to == 0 ? std::string("rollback to none") : fmt::format("rollback to {}", *to)};
  }
  if (p.at <= 0) {
    return fail(Errc::not_found,
                p.at < 0
                    ? std::string("no calibration is active: nothing to roll back")
                    : fmt::format("calibration {} is the first of this sensor: nothing earlier "
                                  "to roll back to (--to none returns to no calibration)",
                                  active));
  }
  return RollbackPlan{p.stack[static_cast<std::size_t>(p.at - 1)], std::string(kRollbackReason)};
}

}  // namespace plumb::storage
