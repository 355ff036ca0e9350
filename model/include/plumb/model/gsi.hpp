// SPDX-License-Identifier: Apache-2.0
// Leica GSI-8 / GSI-16 observation import (text in, Observations out; no file I/O here).
//
// Every rule and constant is written down in docs/gsi.md (the project's GSI notes):
// - one block per line; a block is split into words on runs of blanks and each word is
//   decoded by its own length (docs/gsi.md "Words"): WI in positions 1-2 (1-3 for three-digit
//   WIs such as 531, 538, 560-562), information up to the sign, the data after the sign
//   (8 characters GSI-8, 16 GSI-16). WI 11 and 41 hold the block number in positions 3-6.
//   A word whose information positions are short (real instruments write `86..+0000...`)
//   has no unit: a warning where the word is not needed, an error where it is;
// - units are read per word from position 6 ("Unit codes"); feet are 0.3048 m; 6400 mil;
//   DMS with integer arithmetic; seconds rounded up to 60.0 are carried into the minutes
//   with one warning per file ("Real-file pitfalls");
// - CR, LF or CRLF endings, blank lines, '!' comment lines, ETX; '-----' placeholders read as
//   "no value"; a '.' inside numeric data is not GSI and is named in the error; point ids
//   lose their zero padding but '0' stays '0'; heights (87, 88) optional;
// - faces: V > 180 deg (200 gon) is face II; the observation keeps its face-II values;
// - station blocks (WI 16 or 84-88 without angles) start a new setup once observations were
//   seen; code (41-49) and remark (71-79) blocks are counted and skipped;
// - block times: WI 19 (MMDDhhmm), 17 (DDMMYYYY), 560 (hhmmss), 561 (DDMM), 562 (YYYY),
//   docs/gsi.md "Block times": a date persists until the next date word; the time of a block
//   is in that block. Observation::utc_ns holds it (the instrument clock, read as UTC).
//
// A polar observation is a block with WI 11, 21, 22 and 31 (or 32, then s = HD / sin V).
// A block with an angle but a missing, zero or placeholder distance is skipped and listed in
// GsiImport::skipped with the reason. In an observation block (one with WI 21 or 22) every
// malformed word is a parse_error "line L, word W (WI nn): ..."; in any other block (station,
// code, remark) it is a warning (GsiImport::warnings) and the word or block is skipped.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "plumb/model/observation.hpp"
#include "plumb/result.hpp"

namespace plumb::model {

// A polar observation with where it came from and the optional extras of its block.
struct GsiObservation {
  Observation observation;  // prism = point id (WI 11), angles in degrees
  std::size_t line = 0;     // 1-based line of the block
  bool gsi16 = false;
  std::optional<int> block_number;             // WI 11 positions 3-6, when present
  bool face_two = false;                       // V > 180 deg
  bool distance_from_horizontal = false;       // s derived from WI 32 (no WI 31)
  std::optional<double> reflector_height_m;    // WI 87
  std::optional<double> instrument_height_m;   // WI 88
  std::optional<double> prism_constant_mm;     // WI 58
  std::optional<double> ppm;                   // WI 51 (first value)
  std::optional<double> addition_constant_mm;  // WI 51 (second value)
  std::size_t setup = 0;                       // 0-based instrument setup
};

struct GsiSkipped {
  std::size_t line = 0;
  std::string reason;
};

struct GsiWarning {
  std::size_t line = 0;
  std::string message;
};

struct GsiImport {
  std::vector<GsiObservation> observations;
  std::vector<GsiSkipped> skipped;          // blocks with measurement words but unusable
  std::size_t blocks = 0;                   // data blocks read (comments/blank lines excluded)
  std::size_t other_blocks = 0;             // blocks without 21/22 (station, codes, ...)
  std::vector<GsiWarning> warnings;         // malformed words outside observations, DMS 60 s, ...
  std::size_t setups = 0;                   // instrument setups (station blocks), >= 1 if any
  bool has_time_words = false;              // WI 17/19/560-562 seen
  bool times_decoded = false;               // every observation got a time from the file
  bool times_from_external_source = false;  // set by assign_pointing_times
};

// Parses GSI text (whole file contents). Errors: parse_error with line and word.
Result<GsiImport> parse_gsi(std::string_view text);

// Just the Observations, in file order (what geodesy attitude consumes).
std::vector<Observation> observations_of(const GsiImport& gsi);

// Attaches one UTC time per pointing from another source (e.g. the session's recorded
// pointing times); the count must match. Marks times_from_external_source.
Status assign_pointing_times(GsiImport& gsi, std::span<const std::int64_t> utc_ns);

}  // namespace plumb::model
