// SPDX-License-Identifier: Apache-2.0
// Scaled-integer representation of stored values (docs/storage.md, "Representation").
//
// SQLite stores an INTEGER in 0, 1, 2, 3, 4, 6 or 8 bytes depending on its magnitude
// ("Datatypes In SQLite Version 3", record format), so angles kept as integer micro-degrees
// take 3 bytes up to +-8.38 deg instead of a REAL's 8.
#pragma once

#include <cmath>
#include <cstdint>
#include <optional>

namespace plumb::storage::codec {

inline constexpr double kAngleUnitsPerDeg = 1e6;    // 1 unit = 1 micro-degree (0.0036 arcsec)
inline constexpr double kAzimuthUnitsPerDeg = 1e2;  // 1 unit = 0.01 deg, stored in (-180, 180]
inline constexpr double kTempUnitsPerC = 1e2;       // 1 unit = 0.01 degC
inline constexpr double kLengthUnitsPerM = 1e6;     // 1 unit = 1 micrometre

// A non-finite value has no integer: it is stored as NULL (the quality flags say why).
inline std::optional<std::int64_t> encode(double value, double units_per) {
  if (!std::isfinite(value)) return std::nullopt;
  const double scaled = std::round(value * units_per);
  if (std::fabs(scaled) > 9.0e15) return std::nullopt;  // beyond exact double integers
  return static_cast<std::int64_t>(scaled);
}
inline double decode(std::int64_t units, double units_per) {
  return static_cast<double>(units) / units_per;
}
inline double decode_or_nan(std::optional<std::int64_t> units, double units_per) {
  return units ? decode(*units, units_per) : std::nan("");
}

inline std::optional<std::int64_t> encode_angle(double deg) {
  return encode(deg, kAngleUnitsPerDeg);
}
inline double decode_angle(std::int64_t u) { return decode(u, kAngleUnitsPerDeg); }

// Lean azimuth: wrapped to (-180, 180] so that it fits 2 bytes; read back in [0, 360).
inline std::optional<std::int64_t> encode_azimuth(double deg) {
  if (!std::isfinite(deg)) return std::nullopt;
  double w = std::fmod(deg, 360.0);
  if (w <= -180.0) w += 360.0;
  if (w > 180.0) w -= 360.0;
  return encode(w, kAzimuthUnitsPerDeg);
}
inline double decode_azimuth(std::int64_t u) {
  double d = decode(u, kAzimuthUnitsPerDeg);
  if (d < 0.0) d += 360.0;
  return d >= 360.0 ? 0.0 : d;
}

// Quantise a value the way storage will (tests compare against this).
inline double quantize_angle(double deg) { return decode_angle(*encode_angle(deg)); }

}  // namespace plumb::storage::codec
