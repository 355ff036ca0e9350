// SPDX-License-Identifier: Apache-2.0
// GSI-16 job writer of the simulated total station (gsi_writer.hpp, sim/README.md).
#include "plumb/sim/gsi_writer.hpp"

#include <fmt/format.h>

#include <cmath>
#include <ctime>

namespace plumb::sim {
namespace {

char angle_code(GsiAngleUnit u) {
  switch (u) {
    case GsiAngleUnit::gon:
      return '2';
    case GsiAngleUnit::deg:
      return '3';
    case GsiAngleUnit::dms:
      return '4';
  }
  return '4';
}

std::tm utc_tm(std::int64_t utc_ns) {
  const std::time_t s = static_cast<std::time_t>(utc_ns / 1'000'000'000);
  std::tm tm{};
  ::gmtime_r(&s, &tm);
  return tm;
}

}  // namespace

std::string gsi16_word(int wi, const std::string& info, bool negative, const std::string& data) {
  std::string w = std::to_string(wi) + info;  // positions 1-6
  w.resize(6, '.');
  w += negative ? '-' : '+';
  std::string d = data;
  if (d.size() > 16) d = d.substr(d.size() - 16);
  w += std::string(16 - d.size(), '0') + d;
  return w + ' ';
}

std::string gsi_angle_digits(double deg, GsiAngleUnit unit) {
  switch (unit) {
    case GsiAngleUnit::gon: {
      long long v = std::llround(deg / 360.0 * 400.0 * 1e5);
      if (v >= 40'000'000LL) v -= 40'000'000LL;  // 400 gon is 0
      return std::to_string(v);
    }
    case GsiAngleUnit::deg: {
      long long v = std::llround(deg * 1e5);
      if (v >= 36'000'000LL) v -= 36'000'000LL;
      return std::to_string(v);
    }
    case GsiAngleUnit::dms: {
      // Round to tenths of a second first, then split: the carry is in the integer.
      long long t = std::llround(deg * 36000.0);
      if (t >= 360LL * 36000) t -= 360LL * 36000;
      const long long d = t / 36000, mm = (t % 36000) / 600, ss10 = t % 600;
      return std::to_string(d * 100000 + mm * 1000 + ss10);
    }
  }
  return "0";
}

std::string gsi_length_digits(double m, int unit_code) {
  const double scale = unit_code == 8 ? 1e5 : unit_code == 6 ? 1e4 : 1e3;
  return std::to_string(std::llround(std::fabs(m) * scale));
}

std::string write_gsi_job(const std::vector<PolarReading>& pointings, const GsiJobOptions& o) {
  const std::string u(1, static_cast<char>('0' + o.distance_unit));
  const std::string au(1, angle_code(o.angle_unit));
  std::string out;
  int block = 1;
  auto block_no = [&] { return fmt::format("{:04}", block++ % 10000); };
  // Station block: the instrument at the local origin (manual input, WI position 5 = 1).
  out +=
      "*" + gsi16_word(11, block_no(), false, o.station_id) +
      gsi16_word(84, "..1" + u, false, "0") + gsi16_word(85, "..1" + u, false, "0") +
      gsi16_word(86, "..1" + u, false, "0") +
      gsi16_word(88, "..1" + u, false, gsi_length_digits(o.instrument_height_m, o.distance_unit));
  out += o.line_end;
  for (std::size_t i = 0; i < pointings.size(); ++i) {
    const auto& p = pointings[i];
    if (o.code_blocks && o.pointings_per_position > 0 && i % o.pointings_per_position == 0) {
      const std::size_t pos = i / o.pointings_per_position + 1;
      std::string line = "*" + gsi16_word(41, block_no(), false, "POS") +
                         gsi16_word(42, "....", false, std::to_string(pos));
      out += line + o.line_end;
    }
    std::string line = "*" + gsi16_word(11, block_no(), false, p.prism);
    // Position 4: automatic index on (3); 5: measured, Hz correction on (2); 6: unit.
    line += gsi16_word(21, ".32" + au, false, gsi_angle_digits(p.hz_deg, o.angle_unit));
    line += gsi16_word(22, ".32" + au, false, gsi_angle_digits(p.v_deg, o.angle_unit));
    line += gsi16_word(31, "..0" + u, false, gsi_length_digits(p.s_m, o.distance_unit));
    line += gsi16_word(51, "....", false, "000000000000+000");  // 0 ppm, 0 mm: already applied
    line +=
        gsi16_word(87, "..1" + u, false, gsi_length_digits(o.reflector_height_m, o.distance_unit));
    if (o.time_words != TimeWords::none) {
      const std::tm tm = utc_tm(p.utc_ns);
      if (o.time_words == TimeWords::wi19) {
        line += gsi16_word(
            19, "....", false,
            fmt::format("{:02}{:02}{:02}{:02}", tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min));
        line += gsi16_word(
            17, "....", false,
            fmt::format("{:02}{:02}{:04}", tm.tm_mday, tm.tm_mon + 1, tm.tm_year + 1900));
      } else {
        line += gsi16_word(560, "...", false,
                           fmt::format("{:02}{:02}{:02}", tm.tm_hour, tm.tm_min, tm.tm_sec));
        line += gsi16_word(561, "...", false, fmt::format("{:02}{:02}", tm.tm_mday, tm.tm_mon + 1));
        line += gsi16_word(562, "...", false, fmt::format("{:04}", tm.tm_year + 1900));
      }
    }
    out += line + o.line_end;
  }
  return out;
}

GsiJobOptions gsi_options_of(const CalibrationSpec& spec) {
  GsiJobOptions o;
  o.time_words = spec.time_words;
  o.angle_unit = spec.angle_unit;
  o.distance_unit = spec.distance_unit;
  o.instrument_height_m = spec.instrument_height_m;
  o.reflector_height_m = spec.reflector_height_m;
  o.code_blocks = spec.code_blocks;
  o.pointings_per_position = spec.prisms.size() * (spec.face_two ? 2 : 1);
  return o;
}

}  // namespace plumb::sim
