// SPDX-License-Identifier: Apache-2.0
// Topic names and JSON payloads of the uplink (docs/uplink.md "Topics" and "Payloads"; the
// JSON Schema is docs/uplink.schema.json). Every record carries the key it is deduplicated
// by: (sensor, utc_ns) for samples and rollups, (tower, utc_ns, level) for tower values, the
// event id for events. Angles in degrees (_deg), lengths in metres (_m), times in ns since
// the Unix epoch, UTC (_utc_ns, or utc_ns for a record's own key), docs/conventions.md §1, §7.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "plumb/storage/outbox.hpp"
#include "plumb/storage/types.hpp"

namespace plumb::uplink {

// One MQTT topic level: '/', '+', '#' and control characters become '_' (MQTT 3.1.1 §4.7,
// MQTT 5 §4.7: wildcards and the level separator cannot appear in a topic name's level).
std::string topic_level(std::string_view s);

class Topics {
 public:
  Topics(std::string prefix, std::string_view tower);
  [[nodiscard]] std::string status() const { return base_ + "/status"; }
  [[nodiscard]] std::string samples(std::string_view sensor) const {
    return base_ + "/" + topic_level(sensor) + "/samples";
  }
  [[nodiscard]] std::string tower() const { return base_ + "/tower"; }
  [[nodiscard]] std::string alarm(std::string_view id) const {
    return base_ + "/alarm/" + topic_level(id);
  }
  [[nodiscard]] std::string event() const { return base_ + "/event"; }

 private:
  std::string base_;
};

// A value rounded to 1e-6 of its unit (the storage resolution, docs/storage.md §2), so that
// JSON carries "0.050123", not "0.050123000000000003".
double round6(double v) noexcept;

// Per-minute statistics of one sensor's samples (good quality only, as the stored rollups,
// docs/storage.md "Rollups"); corrected axes over the samples that have them.
struct MinuteRollup {
  std::string sensor_id;
  std::int64_t start_utc_ns = 0;
  std::int64_t n = 0;
  double x_mean_deg = 0, y_mean_deg = 0, x_std_deg = 0, y_std_deg = 0;
  std::int64_t nc = 0;
  double xt_mean_deg = 0, yt_mean_deg = 0, xt_std_deg = 0, yt_std_deg = 0;
};

// Groups samples (key order) into per-sensor minute rollups, per sensor oldest first.
std::vector<MinuteRollup> minute_rollups(const std::vector<storage::KeyedSample>& rows);

std::string samples_payload(std::string_view tower, std::string_view sensor,
                            const std::vector<const storage::StoredSample*>& samples);
// with_std: also the standard deviations (*_std_deg); off by default for the byte budget.
std::string rollups_payload(std::string_view tower, std::string_view sensor,
                            const std::vector<const MinuteRollup*>& rollups, bool with_std);
std::string tower_payload(std::string_view tower, std::string_view base,
                          const std::vector<storage::TowerValue>& values);
std::string events_payload(std::string_view tower,
                           const std::vector<const storage::KeyedEvent*>& events);
// The retained status: "online" with the time, or the last will / an orderly "offline".
std::string status_payload(std::string_view tower, std::string_view state, std::string_view reason,
                           std::optional<std::int64_t> utc_ns, std::string_view version);

// For kinds beginning with "alarm_": the alarm id and the retained payload (the event's JSON
// detail, plus tower, event_kind, event_id and utc_ns). nullopt when the detail is not a JSON
// object with an "id" (then only the event is published).
struct AlarmMessage {
  std::string id;
  std::string payload;
};
std::optional<AlarmMessage> alarm_message(std::string_view tower, const storage::KeyedEvent& e);
[[nodiscard]] inline bool is_alarm_kind(std::string_view kind) noexcept {
  return kind.substr(0, 6) == "alarm_";
}

}  // namespace plumb::uplink
