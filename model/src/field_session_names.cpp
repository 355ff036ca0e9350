// SPDX-License-Identifier: Apache-2.0
// The names of the field session's enumerations (field_session.hpp): window placement,
// grouping rule and position flags, as written in tables, JSON and messages.
#include <string_view>

#include "plumb/enum_names.hpp"
#include "plumb/model/field_session.hpp"

namespace plumb::model {
namespace {

constexpr EnumName<WindowPlacement> kWindowPlacementNames[] = {
    {WindowPlacement::before, "before"},
    {WindowPlacement::centered, "centered"},
    {WindowPlacement::after, "after"},
};

constexpr EnumName<PositionFlag> kPositionFlagNames[] = {
    {PositionFlag::sigma_above_limit, "sigma_above_limit"},
    {PositionFlag::platform_moved, "platform_moved"},
    {PositionFlag::face_disagreement, "face_disagreement"},
    {PositionFlag::repeat_disagreement, "repeat_disagreement"},
    {PositionFlag::missing_prism, "missing_prism"},
    {PositionFlag::unmatched_group, "unmatched_group"},
    {PositionFlag::no_attitude, "no_attitude"},
    {PositionFlag::no_readings, "no_readings"},
    {PositionFlag::readings_excluded, "readings_excluded"},
};

}  // namespace

const char* to_string(WindowPlacement p) noexcept {
  return name_of(kWindowPlacementNames, p, "before");
}

const char* to_string(GroupingRule r) noexcept {
  return r == GroupingRule::file_times ? "file_times" : "marks";
}

const char* to_string(PositionFlag f) noexcept { return name_of(kPositionFlagNames, f, "unknown"); }

std::optional<PositionFlag> position_flag_from_string(std::string_view s) noexcept {
  return from_name(kPositionFlagNames, s);
}

}  // namespace plumb::model
