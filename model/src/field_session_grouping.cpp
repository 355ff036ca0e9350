// SPDX-License-Identifier: Apache-2.0
// Grouping a field session's observations into positions (docs/calibration.md "Grouping"):
// by file times, or by the cycle of the first prism.
#include "field_session_internal.hpp"

namespace plumb::model::fs {

// docs/calibration.md "Grouping": file times -> a gap > group_gap_s or a setup change starts a
// group; otherwise a group starts at a face-I pointing of the file's first prism after another
// prism was seen, or at a setup change.
std::vector<Group> group_by_times(const ObservationFile& f, double gap_s) {
  std::vector<Group> out;
  const FileObservation* prev = nullptr;
  for (const auto& o : f.observations) {
    const bool split = !prev || o.setup != prev->setup ||
                       static_cast<double>(*o.utc_ns - *prev->utc_ns) > gap_s * kNsPerS;
    if (split) out.emplace_back();
    out.back().obs.push_back(&o);
    prev = &o;
  }
  return out;
}

std::vector<Group> group_by_cycle(const ObservationFile& f) {
  std::vector<Group> out;
  if (f.observations.empty()) return out;
  const std::string& first = f.observations.front().point;
  bool other_seen = false;
  const FileObservation* prev = nullptr;
  for (const auto& o : f.observations) {
    const bool start =
        !prev || o.setup != prev->setup || (o.point == first && o.face == 1 && other_seen);
    if (start) {
      out.emplace_back();
      other_seen = false;
    }
    if (o.point != first) other_seen = true;
    out.back().obs.push_back(&o);
    prev = &o;
  }
  return out;
}

}  // namespace plumb::model::fs
