// SPDX-License-Identifier: Apache-2.0
// A raw inclinometer reading as a driver returns it (device axes, before any mapping).
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "plumb/time.hpp"

namespace plumb {

// Quality flags of one reading (bit set). A reading with any of the "bad" bits set is
// stored but never used as good data.
enum QualityFlag : std::uint32_t {
  kQualityOk = 0,
  kQualityOutOfRange = 1u << 0,     // outside the device's measuring range (bad)
  kQualityNonFinite = 1u << 1,      // NaN/inf after decoding (bad)
  kQualityJump = 1u << 2,           // physically impossible step from the previous value (bad)
  kQualityStuck = 1u << 3,          // identical raw value for too long (suspect)
  kQualityClockUnsynced = 1u << 4,  // UTC time stamp from an unsynchronised clock
  kQualityAveraged = 1u << 5,       // mean of several device frames (J1939 at 10 ms)
  kQualityRecovered = 1u << 6,      // first good reading after a fault
  // The sensor has temperature coefficients but the reading carried no temperature: its
  // corrected values are without temperature compensation (docs/conventions.md §6).
  kQualityNoTemperature = 1u << 7,
};
inline constexpr std::uint32_t kQualityBadMask =
    kQualityOutOfRange | kQualityNonFinite | kQualityJump;

// One reading in the device's own axes, after unit decoding only. x_deg/y_deg follow the
// sensor convention of docs/conventions.md §4 only after the configured axis mapping;
// here they are what the device reported, in degrees.
struct RawReading {
  std::string sensor_id;
  Timestamp time;
  double x_deg = 0.0;
  double y_deg = 0.0;
  std::optional<double> temperature_c;
  std::uint32_t quality = kQualityOk;
  double x_spread_deg = 0.0;  // standard deviation when averaged (kQualityAveraged)
  double y_spread_deg = 0.0;
};

}  // namespace plumb
