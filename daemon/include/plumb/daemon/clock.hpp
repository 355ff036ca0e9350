// SPDX-License-Identifier: Apache-2.0
// Whether the kernel considers the wall clock synchronised (adjtimex(2), STA_UNSYNC).
#pragma once

namespace plumb::daemon {

// True when adjtimex reports TIME_ERROR or STA_UNSYNC: UTC stamps are then flagged
// (kQualityClockUnsynced) since a gateway without RTC may boot in 1970 until NTP runs.
bool utc_clock_unsynchronised() noexcept;

}  // namespace plumb::daemon
