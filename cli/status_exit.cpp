// SPDX-License-Identifier: Apache-2.0
// plumbctl status's exit code (status_exit.hpp; docs/protocol.md "plumbctl exit codes").
#include "status_exit.hpp"

#include <fmt/format.h>

#include <algorithm>

namespace plumbctl {
namespace {

std::int64_t count_of(const nlohmann::ordered_json& obj, const char* key) {
  if (!obj.is_object()) return 0;
  const auto it = obj.find(key);
  return it != obj.end() && it->is_number_integer() ? it->get<std::int64_t>() : 0;
}

bool flag_of(const nlohmann::ordered_json& obj, const char* key, bool fallback) {
  if (!obj.is_object()) return fallback;
  const auto it = obj.find(key);
  return it != obj.end() && it->is_boolean() ? it->get<bool>() : fallback;
}

}  // namespace

StatusVerdict status_verdict(const nlohmann::ordered_json& result) {
  StatusVerdict v;
  auto raise = [&](int code, std::string why) {
    v.exit_code = std::max(v.exit_code, code);
    v.reasons.push_back(std::move(why));
  };
  const nlohmann::ordered_json empty = nlohmann::ordered_json::object();
  const auto& h = result.is_object() && result.contains("health") ? result["health"] : empty;
  if (const auto n = count_of(h, "faulted"); n > 0)
    raise(kStatusCritical, fmt::format("{} sensor{} faulted", n, n == 1 ? "" : "s"));
  if (const auto n = count_of(h, "degraded"); n > 0)
    raise(kStatusWarning, fmt::format("{} sensor{} degraded", n, n == 1 ? "" : "s"));
  if (h.is_object() && h.value("storage_state", "") == "faulted")
    raise(kStatusCritical, "storage faulted: " + h.value("storage_error", std::string("?")));
  if (!flag_of(h, "scheduler_alive", true)) raise(kStatusCritical, "the scheduler stalled");
  if (!flag_of(h, "writer_alive", true)) raise(kStatusCritical, "the storage writer stalled");
  // The alarms of issue 14, when the daemon has them: counts of levels at alarm and warn.
  if (result.is_object() && result.contains("alarms")) {
    const auto& a = result["alarms"];
    if (const auto n = count_of(a, "alarm"); n > 0)
      raise(kStatusCritical, fmt::format("{} alarm{}", n, n == 1 ? "" : "s"));
    if (const auto n = count_of(a, "warn"); n > 0)
      raise(kStatusWarning, fmt::format("{} warning{}", n, n == 1 ? "" : "s"));
  }
  return v;
}

}  // namespace plumbctl
