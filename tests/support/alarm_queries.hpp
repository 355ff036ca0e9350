// SPDX-License-Identifier: Apache-2.0
// Test support: what a running plumbd says about one alarm (docs/protocol.md `alarms`) and
// what its database holds about it (docs/storage.md, events). Header-only: it reads the
// database with plumb::storage, which only the tests that include it link.
#pragma once

#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "plumb/storage/reader.hpp"
#include "socket_client.hpp"

namespace plumb::testing {

// The entry of alarm `id` in the `alarms` reply on `socket_path`; nullopt when there is no
// ok reply or the alarm is not listed.
inline std::optional<nlohmann::json> listed_alarm(const std::string& socket_path,
                                                  const std::string& id) {
  auto r = request(socket_path, "alarms");
  if (!r || !r->value("ok", false)) return std::nullopt;
  for (const auto& a : (*r)["result"]["alarms"])
    if (a["id"] == id) return a;
  return std::nullopt;
}

// The stored events of `kind` whose detail names alarm `id`, in the database at `db_path`
// (-1: it cannot be read).
inline int stored_alarm_events(const std::string& db_path, plumb::storage::EventKind kind,
                               const std::string& id) {
  auto rd = plumb::storage::Reader::open(db_path);
  if (!rd) return -1;
  auto evs = rd->events(0, std::numeric_limits<std::int64_t>::max(), 10000);
  if (!evs) return -1;
  int n = 0;
  for (const auto& e : *evs) {
    if (e.event.kind != kind) continue;
    const auto j = nlohmann::json::parse(e.event.detail, nullptr, false);
    if (j.is_object() && j.value("id", "") == id) ++n;
  }
  return n;
}

}  // namespace plumb::testing
