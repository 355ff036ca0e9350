// SPDX-License-Identifier: Apache-2.0
// The pieces of the field session computation (field_session.cpp, compute_field_session),
// each in its own file: grouping the observations into positions
// (field_session_grouping.cpp), the geodetic side of a position (field_session_geodetic.cpp)
// and its measured side (field_session_measured.cpp). Rules in docs/calibration.md.
// Private to plumb::model.
#pragma once

#include <span>
#include <string>
#include <vector>

#include "plumb/model/field_session.hpp"

namespace plumb::model::fs {

inline constexpr double kNsPerS = 1e9;

// ---- field_session.cpp: shared helpers ----

// v with `decimals` decimals (printf %.*f).
std::string fmt_fixed(double v, int decimals);
// The median of v, 0 when empty.
double median(std::vector<double> v);
// Signed difference a - b of two directions, in (-180, 180].
double angle_diff_deg(double a, double b);
// Adds flag f with its message to the row, once per flag.
void add_flag(PositionRow* row, PositionFlag f, std::string msg);

// ---- field_session_grouping.cpp ----

struct Group {
  std::vector<const FileObservation*> obs;
};

// docs/calibration.md "Grouping": file times -> a gap > group_gap_s or a setup change starts a
// group; otherwise a group starts at a face-I pointing of the file's first prism after another
// prism was seen, or at a setup change.
std::vector<Group> group_by_times(const ObservationFile& f, double gap_s);
std::vector<Group> group_by_cycle(const ObservationFile& f);

// ---- field_session_geodetic.cpp ----

// Agreement of face I/II and of repeated same-face pointings of each prism
// (docs/calibration.md "Gates"), as flags of the row.
void check_agreement(const Group& g, const FieldSessionOptions& opt, PositionRow* row);
// The platform attitude of a group and its predicted 1-sigma (sigma gate, geometry note).
void compute_geodetic(const Group& g, const FieldSessionOptions& opt, PositionRow* row);

// ---- field_session_measured.cpp ----

// The inclinometer's mean pitch/roll in the window at the row's mark, with the movement and
// quality gates.
void compute_measured(std::span<const SessionReading> readings, const FieldSessionOptions& opt,
                      PositionRow* row);

}  // namespace plumb::model::fs
