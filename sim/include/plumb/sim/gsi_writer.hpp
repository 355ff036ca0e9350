// SPDX-License-Identifier: Apache-2.0
// The simulated total station's job file: Leica GSI-16 blocks written by plumbsim's rig.
//
// The simulator's own encoder (it does not use model/'s parser). The layout, word by word,
// is sim/README.md "The GSI-16 job": a station block (WI 11, 84-86, 88), then one polar
// block per pointing, `*11BBBB+<point id> 21.<i><m><u>+<Hz> 22.<i><m><u>+<V> 31..0<u>+<s>
// 51....+<ppm>+<mm> 87...0+<hr>` with the optional block time words (WI 19 MMDDhhmm and
// WI 17 DDMMYYYY, or WI 560 hhmmss, 561 DDMM, 562 YYYY; UTC), and with optional code blocks
// (WI 41, 42) before each position. Every word is 24 characters: WI, information,
// sign, 16 data digits, blank.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "plumb/sim/calibration_rig.hpp"

namespace plumb::sim {

struct GsiJobOptions {
  TimeWords time_words = TimeWords::none;
  GsiAngleUnit angle_unit = GsiAngleUnit::dms;
  int distance_unit = 6;  // 0: 1 mm, 6: 0.1 mm, 8: 0.01 mm
  double instrument_height_m = 1.55;
  double reflector_height_m = 0.0;
  std::string station_id = "STN1";
  bool code_blocks = false;  // a code block "POSk" before each position's first pointing
  std::size_t pointings_per_position = 0;  // for code blocks: pointings per position
  std::string line_end = "\r\n";
};

// One GSI-16 word: wi (2 or 3 digits), information (the characters after the WI up to
// position 6), sign and data (right-aligned, zero-padded to 16).
std::string gsi16_word(int wi, const std::string& info, bool negative, const std::string& data);

// Angle data digits in unit code 2 (gon, 3/5), 3 (deg, 3/5) or 4 (DDD.MMSSs, tenths of a
// second; integer arithmetic, seconds never written as 60).
std::string gsi_angle_digits(double deg, GsiAngleUnit unit);
// Length data digits in unit code 0, 6 or 8 (metres with 3, 4 or 5 implied decimals).
std::string gsi_length_digits(double m, int unit_code);

// The whole job: station block, then every pointing in order (block numbers from 1).
std::string write_gsi_job(const std::vector<PolarReading>& pointings, const GsiJobOptions& o);

// The options a rig's spec asks for (time words, units, heights, code blocks).
GsiJobOptions gsi_options_of(const CalibrationSpec& spec);

}  // namespace plumb::sim
