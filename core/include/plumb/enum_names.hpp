// SPDX-License-Identifier: Apache-2.0
// Enum <-> name tables: an enumeration's names (as written in tables, JSON, config files and
// messages) listed once, as {value, name} pairs, and looked up both ways:
//
//   constexpr EnumName<Severity> kSeverityNames[] = {
//       {Severity::ok, "ok"},
//       {Severity::warn, "warn"},
//       {Severity::alarm, "alarm"},
//   };
//   name_of(kSeverityNames, Severity::warn, "?")  // "warn"; "?" for a value not listed
//   from_name(kSeverityNames, "alarm")            // Severity::alarm; std::nullopt if unknown
//
// List every value: unlike a switch (-Wswitch), a table that misses a value compiles, and
// name_of then gives the fallback. A table is searched front to back, which for a few dozen
// entries is as fast as a switch.
#pragma once

#include <cstddef>
#include <optional>
#include <string_view>

namespace plumb {

template <typename Enum>
struct EnumName {
  Enum value;
  const char* name;
};

// The name of `value` in `table`, or `fallback` where the table does not list it.
template <typename Enum, std::size_t N>
constexpr const char* name_of(const EnumName<Enum> (&table)[N], Enum value,
                              const char* fallback) noexcept {
  for (const auto& entry : table)
    if (entry.value == value) return entry.name;
  return fallback;
}

// The value named `name` in `table` (exact, case-sensitive match), or std::nullopt.
template <typename Enum, std::size_t N>
constexpr std::optional<Enum> from_name(const EnumName<Enum> (&table)[N],
                                        std::string_view name) noexcept {
  for (const auto& entry : table)
    if (name == entry.name) return entry.value;
  return std::nullopt;
}

}  // namespace plumb
