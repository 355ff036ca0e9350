// SPDX-License-Identifier: Apache-2.0
// ReadingValidator: range, finiteness and jump checks of readings on the poll path.
#include "plumb/poller/validation.hpp"

#include <algorithm>
#include <cmath>

#include "plumb/time.hpp"

namespace plumb::poller {

bool ReadingValidator::is_jump(const Point& from, const RawReading& r) const {
  const double dt_s =
      static_cast<double>(std::max<std::int64_t>(0, r.time.mono_ns - from.mono_ns)) /
      static_cast<double>(kNsPerS);
  const double allowed = limits_.max_step_deg + limits_.max_rate_deg_per_s * dt_s;
  return std::fabs(r.x_deg - from.x_deg) > allowed || std::fabs(r.y_deg - from.y_deg) > allowed;
}

Verdict ReadingValidator::check(RawReading& r) {
  if (!std::isfinite(r.x_deg) || !std::isfinite(r.y_deg) ||
      (r.temperature_c && !std::isfinite(*r.temperature_c))) {
    r.quality |= kQualityNonFinite;
    return Verdict::flagged;
  }
  if (r.x_deg < limits_.min_deg || r.x_deg > limits_.max_deg || r.y_deg < limits_.min_deg ||
      r.y_deg > limits_.max_deg) {
    r.quality |= kQualityOutOfRange;
    return Verdict::flagged;
  }
  const Point here{r.x_deg, r.y_deg, r.time.mono_ns};
  if (limits_.max_step_deg > 0.0 && last_good_ && is_jump(*last_good_, r)) {
    // Consecutive jumps that agree with each other count towards a new level.
    if (jump_candidate_ && !is_jump(*jump_candidate_, r))
      ++consecutive_jumps_;
    else
      consecutive_jumps_ = 1;
    jump_candidate_ = here;
    if (limits_.rebaseline_after > 0 && consecutive_jumps_ >= limits_.rebaseline_after) {
      last_good_ = here;
      jump_candidate_.reset();
      consecutive_jumps_ = 0;
      return Verdict::rebaselined;
    }
    r.quality |= kQualityJump;
    return Verdict::flagged;
  }
  last_good_ = here;
  jump_candidate_.reset();
  consecutive_jumps_ = 0;
  return Verdict::good;
}

void ReadingValidator::reset() noexcept {
  last_good_.reset();
  jump_candidate_.reset();
  consecutive_jumps_ = 0;
}

}  // namespace plumb::poller
