// SPDX-License-Identifier: Apache-2.0
// Names, units and presets of the alarm kinds (spec.hpp, docs/alarms.md).
#include "plumb/alarms/spec.hpp"

#include <array>

namespace plumb::alarms {
namespace {

constexpr std::array<Kind, 6> kKinds{Kind::plumbness, Kind::tilt,         Kind::displacement,
                                     Kind::rate,      Kind::disagreement, Kind::silent};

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

const char* to_string(Kind k) noexcept {
  switch (k) {
    case Kind::plumbness:
      return "plumbness";
    case Kind::tilt:
      return "tilt";
    case Kind::displacement:
      return "displacement";
    case Kind::rate:
      return "rate";
    case Kind::disagreement:
      return "disagreement";
    case Kind::silent:
      return "silent";
  }
  return "?";
}

std::optional<Kind> kind_from_string(std::string_view s) noexcept {
  for (Kind k : kKinds) {
    if (s == to_string(k)) return k;
  }
  return std::nullopt;
}

const char* unit_of(Kind k) noexcept {
  switch (k) {
    case Kind::plumbness:
      return "m/m";
    case Kind::tilt:
      return "deg";
    case Kind::displacement:
      return "mm";
    case Kind::rate:
      return "deg/h";
    case Kind::disagreement:
      return "deg";
    case Kind::silent:
      return "s";
  }
  return "?";
}

bool is_structural(Kind k) noexcept {
  return k == Kind::plumbness || k == Kind::tilt || k == Kind::displacement || k == Kind::rate;
}

const char* to_string(Severity s) noexcept {
  switch (s) {
    case Severity::ok:
      return "ok";
    case Severity::warn:
      return "warn";
    case Severity::alarm:
      return "alarm";
  }
  return "?";
}

std::optional<Severity> severity_from_string(std::string_view s) noexcept {
  for (Severity v : {Severity::ok, Severity::warn, Severity::alarm}) {
    if (s == to_string(v)) return v;
  }
  return std::nullopt;
}

const char* to_string(State s) noexcept {
  switch (s) {
    case State::ok:
      return "ok";
    case State::warn:
      return "warn";
    case State::alarm:
      return "alarm";
    case State::acknowledged:
      return "acknowledged";
  }
  return "?";
}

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
