// SPDX-License-Identifier: Apache-2.0
// The names of the field session's enumerations (field_session.hpp): window placement,
// grouping rule and position flags, as written in tables, JSON and messages.
#include <string_view>

#include "plumb/model/field_session.hpp"

namespace plumb::model {

const char* to_string(WindowPlacement p) noexcept {
  switch (p) {
    case WindowPlacement::before:
      return "before";
    case WindowPlacement::centered:
      return "centered";
    case WindowPlacement::after:
      return "after";
  }
  return "before";
}

const char* to_string(GroupingRule r) noexcept {
  return r == GroupingRule::file_times ? "file_times" : "marks";
}

namespace {
constexpr PositionFlag kAllFlags[] = {
    PositionFlag::sigma_above_limit, PositionFlag::platform_moved,
    PositionFlag::face_disagreement, PositionFlag::repeat_disagreement,
    PositionFlag::missing_prism,     PositionFlag::unmatched_group,
    PositionFlag::no_attitude,       PositionFlag::no_readings,
    PositionFlag::readings_excluded};
}  // namespace

const char* to_string(PositionFlag f) noexcept {
  switch (f) {
    case PositionFlag::sigma_above_limit:
      return "sigma_above_limit";
    case PositionFlag::platform_moved:
      return "platform_moved";
    case PositionFlag::face_disagreement:
      return "face_disagreement";
    case PositionFlag::repeat_disagreement:
      return "repeat_disagreement";
    case PositionFlag::missing_prism:
      return "missing_prism";
    case PositionFlag::unmatched_group:
      return "unmatched_group";
    case PositionFlag::no_attitude:
      return "no_attitude";
    case PositionFlag::no_readings:
      return "no_readings";
    case PositionFlag::readings_excluded:
      return "readings_excluded";
  }
  return "unknown";
}

std::optional<PositionFlag> position_flag_from_string(std::string_view s) noexcept {
  for (PositionFlag f : kAllFlags)
    if (s == to_string(f)) return f;
  return std::nullopt;
}

}  // namespace plumb::model
