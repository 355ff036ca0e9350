// SPDX-License-Identifier: Apache-2.0
// Plausibility checks of one reading: measuring range, non-finite values, impossible jumps.
//
// A reading that fails a check is flagged (reading.hpp quality bits) and still delivered, so
// that storage keeps it, but it is never used as good data. A "jump" is a step from the last
// good reading larger than max_step_deg + max_rate_deg_per_s * dt: a tower cannot lean that
// fast, a glitching sensor can. After rebaseline_after consecutive jumps that agree with each
// other the new level is accepted (a re-mounted or knocked sensor), with an event.
#pragma once

#include <cstdint>
#include <optional>

#include "plumb/reading.hpp"

namespace plumb::poller {

struct ValidationLimits {
  double min_deg = -180.0;  // measuring range of the device axes
  double max_deg = 180.0;
  double max_step_deg = 0.0;        // 0 disables the jump check
  double max_rate_deg_per_s = 0.0;  // added to max_step_deg per second since the last good one
  int rebaseline_after = 5;         // consecutive consistent jumps accepted as a new level
};

enum class Verdict : std::uint8_t { good, flagged, rebaselined };

class ReadingValidator {
 public:
  explicit ReadingValidator(ValidationLimits limits = {}) : limits_(limits) {}

  // Sets the quality bits of `r` (OutOfRange, NonFinite, Jump); returns what happened.
  Verdict check(RawReading& r);
  void reset() noexcept;  // forget the last good reading (after a power cycle)

 private:
  struct Point {
    double x_deg;
    double y_deg;
    std::int64_t mono_ns;
  };
  [[nodiscard]] bool is_jump(const Point& from, const RawReading& r) const;

  ValidationLimits limits_;
  std::optional<Point> last_good_;
  std::optional<Point> jump_candidate_;
  int consecutive_jumps_ = 0;
};

}  // namespace plumb::poller
