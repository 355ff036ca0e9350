// SPDX-License-Identifier: Apache-2.0
// Angle and length units: conversions with the unit in every name (docs/conventions.md).
#pragma once

#include <cmath>
#include <numbers>

namespace plumb::units {

inline constexpr double kPi = std::numbers::pi;
inline constexpr double kDegPerRad = 180.0 / kPi;
inline constexpr double kRadPerDeg = kPi / 180.0;
inline constexpr double kDegPerGon = 0.9;  // 400 gon = 360 deg
inline constexpr double kArcsecPerDeg = 3600.0;
inline constexpr double kMmPerM = 1000.0;

constexpr double deg_to_rad(double deg) { return deg * kRadPerDeg; }
constexpr double rad_to_deg(double rad) { return rad * kDegPerRad; }
constexpr double gon_to_deg(double gon) { return gon * kDegPerGon; }
constexpr double deg_to_gon(double deg) { return deg / kDegPerGon; }
constexpr double arcsec_to_deg(double arcsec) { return arcsec / kArcsecPerDeg; }
constexpr double arcsec_to_rad(double arcsec) { return deg_to_rad(arcsec_to_deg(arcsec)); }
constexpr double deg_to_arcsec(double deg) { return deg * kArcsecPerDeg; }
constexpr double mm_to_m(double mm) { return mm / kMmPerM; }
constexpr double m_to_mm(double m) { return m * kMmPerM; }

// Sexagesimal DDD.MMSS (as written by total stations set to "DMS"): 12.3045 is
// 12 deg 30' 45". Seconds may carry further decimals (12.304512 = 12 deg 30' 45.12").
// The sign applies to the whole value. Validation (MM < 60, SS < 60) is the parser's job.
inline double dms_to_deg(double dddmmss) {
  const double sign = dddmmss < 0 ? -1.0 : 1.0;
  const double a = std::fabs(dddmmss);
  // Work in integer hundredths of arcseconds-ish to avoid 0.29999 artefacts.
  double deg = std::floor(a + 1e-12);
  const double rest = (a - deg) * 100.0;
  double min = std::floor(rest + 1e-9);
  const double sec = (rest - min) * 100.0;
  return sign * (deg + min / 60.0 + sec / 3600.0);
}

// Wrap an angle to [0, 360).
inline double wrap_360_deg(double deg) {
  double r = std::fmod(deg, 360.0);
  if (r < 0) r += 360.0;
  return r >= 360.0 ? 0.0 : r;
}

// Wrap an angle to (-180, 180].
inline double wrap_180_deg(double deg) {
  double r = wrap_360_deg(deg);
  return r > 180.0 ? r - 360.0 : r;
}

}  // namespace plumb::units
