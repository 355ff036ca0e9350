// SPDX-License-Identifier: Apache-2.0
// Total-station observations of the platform prisms (docs/conventions.md §2).
#pragma once

#include <cstdint>
#include <optional>
#include <string>

namespace plumb::model {

// Units in which a file writes its angles; values are converted to degrees on input.
enum class AngleUnit { deg, gon, dms };

// One polar observation of a prism, angles already in degrees.
struct Observation {
  std::string prism;                   // prism id, e.g. "P1"
  double hz_deg = 0.0;                 // horizontal direction (circle reading), clockwise
  double v_deg = 0.0;                  // zenith angle; [180, 360) means face II
  double s_m = 0.0;                    // slope distance
  std::optional<std::int64_t> utc_ns;  // time of the observation, when recorded
};

// Instrument precision (1-sigma): angles sigma_angle_arcsec for Hz and V alike; distances
// dist_mm + dist_ppm * s. Default: Leica TC802, 2" and 2 mm + 2 ppm (paper, section 3).
struct InstrumentPrecision {
  double angle_arcsec = 2.0;
  double dist_mm = 2.0;
  double dist_ppm = 2.0;
};

}  // namespace plumb::model
