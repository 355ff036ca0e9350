// SPDX-License-Identifier: Apache-2.0
// The scaled-integer quantisation of stored samples (writer_db.hpp, quantized; units in
// plumb/storage/codec.hpp, docs/storage.md): what a reader gets back for a sample written.
#include <cmath>

#include "plumb/storage/codec.hpp"
#include "writer_db.hpp"

namespace plumb::storage {

using namespace codec;

Sample quantized(const Sample& s) {
  Sample q = s;
  q.x_deg = decode_or_nan(encode_angle(s.x_deg), kAngleUnitsPerDeg);
  q.y_deg = decode_or_nan(encode_angle(s.y_deg), kAngleUnitsPerDeg);
  if (q.corrected) {
    auto& c = *q.corrected;
    c.xt_deg = decode_or_nan(encode_angle(c.xt_deg), kAngleUnitsPerDeg);
    c.yt_deg = decode_or_nan(encode_angle(c.yt_deg), kAngleUnitsPerDeg);
    c.tilt_deg = decode_or_nan(encode_angle(c.tilt_deg), kAngleUnitsPerDeg);
    const auto az = encode_azimuth(c.lean_azimuth_deg);
    c.lean_azimuth_deg = az ? decode_azimuth(*az) : std::nan("");
  }
  if (q.temperature_c) {
    const auto t = encode(*q.temperature_c, kTempUnitsPerC);
    if (t)
      q.temperature_c = decode(*t, kTempUnitsPerC);
    else
      q.temperature_c.reset();
  }
  return q;
}

}  // namespace plumb::storage
