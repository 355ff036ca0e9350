// SPDX-License-Identifier: Apache-2.0
// Names, units and presets of the alarm kinds (spec.hpp, docs/alarms.md).
#include "plumb/alarms/spec.hpp"

#include <array>

#include "plumb/enum_names.hpp"

namespace plumb::alarms {
namespace {

// docs/alarms.md "Presets": the figures of the tower standards, as ratios of horizontal
// offset to vertical distance. Presets for the site engineer to confirm, not advice.
constexpr std::array<Preset, 4> kPresets{{
    {"tia-222-plumbness", 0.0025,
     "TIA-222: horizontal offset at most 0.25 % of the vertical "
     "distance between two elevations"},
    {"eia-222-d-guyed", 1.0 / 400.0, "EIA-222-D: guyed tower plumbness 1:400"},
    {"eia-222-d-self-supporting", 1.0 / 250.0, "EIA-222-D: self-supporting tower plumbness 1:250"},
    {"eia-222-d-guyed-linearity", 1.0 / 1000.0, "EIA-222-D: guyed tower linearity 1:1000"},
}};

}  // namespace

constexpr EnumName<Kind> kKindNames[] = {
    {Kind::plumbness, "plumbness"},       {Kind::tilt, "tilt"},
    {Kind::displacement, "displacement"}, {Kind::rate, "rate"},
    {Kind::disagreement, "disagreement"}, {Kind::silent, "silent"},
};

const char* to_string(Kind k) noexcept { return name_of(kKindNames, k, "?"); }

std::optional<Kind> kind_from_string(std::string_view s) noexcept {
  return from_name(kKindNames, s);
}

constexpr EnumName<Kind> kKindUnits[] = {
    {Kind::plumbness, "m/m"}, {Kind::tilt, "deg"},         {Kind::displacement, "mm"},
    {Kind::rate, "deg/h"},    {Kind::disagreement, "deg"}, {Kind::silent, "s"},
};

const char* unit_of(Kind k) noexcept { return name_of(kKindUnits, k, "?"); }

bool is_structural(Kind k) noexcept {
  return k == Kind::plumbness || k == Kind::tilt || k == Kind::displacement || k == Kind::rate;
}

constexpr EnumName<Severity> kSeverityNames[] = {
    {Severity::ok, "ok"},
    {Severity::warn, "warn"},
    {Severity::alarm, "alarm"},
};

const char* to_string(Severity s) noexcept { return name_of(kSeverityNames, s, "?"); }

std::optional<Severity> severity_from_string(std::string_view s) noexcept {
  return from_name(kSeverityNames, s);
}

constexpr EnumName<State> kStateNames[] = {
    {State::ok, "ok"},
    {State::warn, "warn"},
    {State::alarm, "alarm"},
    {State::acknowledged, "acknowledged"},
};

const char* to_string(State s) noexcept { return name_of(kStateNames, s, "?"); }

const char* to_string(Against a) noexcept {
  return a == Against::reference ? "reference" : "absolute";
}

std::span<const Preset> plumbness_presets() noexcept { return kPresets; }

const Preset* find_preset(std::string_view name) noexcept {
  for (const auto& p : kPresets) {
    if (name == p.name) return &p;
  }
  return nullptr;
}

}  // namespace plumb::alarms
