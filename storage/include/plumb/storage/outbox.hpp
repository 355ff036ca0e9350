// SPDX-License-Identifier: Apache-2.0
// The database as the uplink's outbox (docs/uplink.md "Store-and-forward"): stored rows after
// a key, oldest first, and the uplinks' cursors. Reads on a Reader's connection.
#pragma once

#include <compare>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "plumb/storage/reader.hpp"
#include "plumb/storage/types.hpp"

namespace plumb::storage {

// The order of a stream's rows: samples (utc_ns, sensors.id), the primary key of `samples`;
// tower values (utc_ns, level); events (id, 0).
struct OutboxKey {
  std::int64_t utc_ns = std::numeric_limits<std::int64_t>::min();
  std::int64_t sub = std::numeric_limits<std::int64_t>::min();
  auto operator<=>(const OutboxKey&) const = default;
  // Before every row (no cursor stored yet).
  static constexpr OutboxKey before_all() { return {}; }
  // After every row stamped at or before utc_ns.
  static constexpr OutboxKey end_of(std::int64_t utc_ns) {
    return {utc_ns, std::numeric_limits<std::int64_t>::max()};
  }
};

struct KeyedSample {
  OutboxKey key;
  StoredSample stored;
};

struct KeyedTowerValue {
  OutboxKey key;  // (utc_ns, level)
  TowerValue value;
};

struct KeyedEvent {
  std::int64_t id = 0;
  std::string kind;  // the stored text, also for kinds this build does not know
  Event event;
};

// Samples with after < key <= until, oldest first, at most limit.
SqlResult<std::vector<KeyedSample>> samples_after(Reader& r, OutboxKey after, OutboxKey until,
                                                  std::int64_t limit);
// The newest and oldest stored sample keys; nullopt when there is none.
SqlResult<std::optional<OutboxKey>> newest_sample_key(Reader& r);
SqlResult<std::optional<OutboxKey>> oldest_sample_key(Reader& r);
// A tower's stored values with after < (utc_ns, level) <= until, oldest first, at most limit.
SqlResult<std::vector<KeyedTowerValue>> tower_values_after(Reader& r, const std::string& tower,
                                                           OutboxKey after, OutboxKey until,
                                                           std::int64_t limit);
SqlResult<std::optional<OutboxKey>> newest_tower_key(Reader& r, const std::string& tower);
// Events with after_id < id <= until_id, by id, at most limit.
SqlResult<std::vector<KeyedEvent>> events_after(Reader& r, std::int64_t after_id,
                                                std::int64_t until_id, std::int64_t limit);
SqlResult<std::optional<std::int64_t>> newest_event_id(Reader& r);
// The stored cursor of one uplink stream; nullopt when none was stored.
SqlResult<std::optional<UplinkCursor>> uplink_cursor(Reader& r, const std::string& uplink,
                                                     const std::string& stream);

}  // namespace plumb::storage
