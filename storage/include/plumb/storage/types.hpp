// SPDX-License-Identifier: Apache-2.0
// Plain value types that cross the plumb::storage API (samples, events, calibrations, ...).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "plumb/time.hpp"

namespace plumb::storage {

// Corrected tower-frame tilt of one sample (docs/conventions.md §5, names of §7).
struct CorrectedTilt {
  double xt_deg = 0.0;
  double yt_deg = 0.0;
  double tilt_deg = 0.0;
  double lean_azimuth_deg = 0.0;    // clockwise from north, [0, 360)
  std::int64_t calibration_id = 0;  // calibrations.id that produced these values
};

// One polled sample as the daemon hands it to storage.
struct Sample {
  std::string sensor_id;
  Timestamp time;
  double x_deg = 0.0;  // raw device axes, as read (§7 x_deg/y_deg)
  double y_deg = 0.0;
  std::optional<CorrectedTilt> corrected;  // absent when no calibration applies
  std::optional<double> temperature_c;
  std::uint32_t quality = 0;  // plumb::QualityFlag bits
};

// A sample read back: the stored (quantised) values plus where it came from.
struct StoredSample {
  Sample sample;
  std::string boot_id;  // kernel boot id of the boot mono_ns belongs to
};

// Derived per-level tilt and top displacement of one tower at one instant (§5).
struct TowerValue {
  std::string tower_id;
  std::int64_t utc_ns = 0;
  int level = 0;  // 1..n for a level, 0 for the top (displacement only)
  double xt_deg = 0.0;
  double yt_deg = 0.0;
  double dx_t_m = 0.0;
  double dy_t_m = 0.0;
  double dn_m = 0.0;
  double de_m = 0.0;
};

// A tower's per-level axis tilts at one stored instant (tower_values, levels 1..n).
struct TowerLevelTilt {
  int level = 0;  // 1..n, bottom up
  double xt_deg = 0.0;
  double yt_deg = 0.0;
};

// A tower's reference epoch for the change since it (docs/conventions.md §5, docs/storage.md
// "tower_references"): the stored tower values nearest the epoch asked for, copied. Never
// overwritten: setting a new reference adds a row, and the newest is the current one.
struct TowerReference {
  std::int64_t id = 0;  // 0: not stored (values looked up for a time, tower --since TIME)
  std::string tower_id;
  std::int64_t epoch_utc_ns = 0;   // the epoch asked for
  std::int64_t values_utc_ns = 0;  // the stored tower values used (nearest to the epoch)
  std::int64_t set_utc_ns = 0;
  std::string set_by;                  // the peer that set it (PeerCredentials::describe)
  std::vector<TowerLevelTilt> levels;  // bottom up
};

// The stored state of one alarm (docs/storage.md "alarm_states", docs/alarms.md "Restart"):
// one row per alarm id, replaced at every change, read back at start.
struct AlarmStateRow {
  std::string id;
  std::string kind;      // plumb::alarms::to_string(Kind)
  std::string severity;  // ok, warn, alarm
  bool acknowledged = false;
  std::string acknowledged_by;
  std::string reason;
  std::optional<double> value;  // the value at the change, in `unit`
  double limit = 0.0;
  std::string unit;
  std::int64_t since_utc_ns = 0;
  std::int64_t updated_utc_ns = 0;
};

// Per-level means of the stored tower values of one time bucket (tower.history).
struct TowerBucket {
  std::int64_t start_utc_ns = 0;
  std::int64_t count = 0;              // stored instants in the bucket (of its lowest level)
  std::vector<TowerLevelTilt> levels;  // means, bottom up
};

// Event kinds. The stored text is to_string(kind).
enum class EventKind : std::uint8_t {
  sensor_state,  // a sensor changed state (ok, degraded, faulted, ...)
  power_cycle,   // a sensor's power switch cycled (its detail says which step); before
                 // issue 13 also the gateway's boot record, read back as `boot`
  daemon_start,
  daemon_stop,
  reload,              // configuration reload
  calibration_change,  // a calibration was added, activated or rolled back
  storage_fault,       // disk full, read-only, locked, corrupt, I/O error
  storage_resumed,     // writing resumed after a fault
  storage_note,        // storage housekeeping worth a line (corrupt file moved aside, ...)
  access_denied,       // the socket refused a request (peer credentials); detail says who
  clock_step,          // the wall clock was stepped (set) by more than the threshold; detail: size
  tower_reference,     // a tower's reference epoch was set (docs/conventions.md §5); detail: which
  power_fail,          // the power-fail input was asserted: everything buffered was committed
  power_restored,      // the power-fail input was released again (the cut did not come)
  uplink_connected,    // the MQTT uplink connected to its broker (docs/uplink.md); detail: broker
  uplink_disconnected,  // the uplink lost its broker; detail: why
  uplink_auth_failed,   // the broker refused the uplink's credentials; detail: reason code
  gap,                  // stored data pruned before the uplink sent it; detail: JSON span
  // Alarms (docs/alarms.md "Events"); detail: a JSON object {id, kind, state,
  // previous_state, value, limit, unit, level?, sensor?}; the uplink publishes it retained on
  // plumb/v1/<tower>/alarm/<id> (docs/uplink.md).
  alarm_raised,        // an alarm's severity rose (ok -> warn -> alarm)
  alarm_cleared,       // an alarm's severity fell (hysteresis and persistence passed)
  alarm_acknowledged,  // an administrator acknowledged an active alarm
  alarm_hook_failed,   // the on_alarm program failed, timed out or a run was dropped
  clock_sync,          // the kernel's clock-sync state changed (adjtimex); detail: which way
  boot,                // a new kernel boot id was seen (detail "boot ID"; docs/storage.md)
  // Stored as text (events.kind): a new kind needs no migration; append here, and keep
  // event_kind_from_string's loop ending at the last one.
};
const char* to_string(EventKind kind) noexcept;
std::optional<EventKind> event_kind_from_string(const std::string& s) noexcept;

struct Event {
  Timestamp time;
  EventKind kind = EventKind::storage_note;
  std::string sensor_id;  // empty when not about one sensor
  std::string detail;     // free text or JSON
};

struct StoredEvent {
  std::int64_t id = 0;
  Event event;
};

// An uplink's cursor (docs/uplink.md "Store-and-forward"): everything of `stream` up to and
// including the key (key_utc_ns, key_sub) was acknowledged by the broker. Enqueued like a
// sample: it commits with the next batch (the durability window), never on its own.
struct UplinkCursor {
  std::string uplink;           // the uplink's name ([uplink] name)
  std::string stream;           // "samples", "tower", "events"
  std::int64_t key_utc_ns = 0;  // samples, tower: utc_ns; events: the event id
  std::int64_t key_sub = 0;     // samples: sensors.id; tower: level; events: 0
  std::int64_t updated_utc_ns = 0;
};

// A configured sensor as the daemon last saw it.
struct SensorInfo {
  std::string sensor_id;
  std::string config_json;  // the sensor's configuration, as the daemon holds it
  std::string state;        // ok, degraded, faulted, disabled, ...
  std::int64_t updated_utc_ns = 0;
};

// One calibration parameter with its standard error (unit in the name, e.g. "k_x_deg").
struct CalibrationParameter {
  std::string name;
  double value = 0.0;
  double std_error = 0.0;
};

// A calibration as applied. Never overwritten: a change is a new row.
struct Calibration {
  std::int64_t id = 0;  // assigned by storage
  std::string sensor_id;
  std::string model;  // "additive", "mounting", ...
  std::vector<CalibrationParameter> parameters;
  std::string provenance_json;  // sessions, observations or the source file
  std::string applied_by;
  std::int64_t applied_utc_ns = 0;
};

// One activation: from utc_ns on, calibration_id is the active one for sensor_id.
struct CalibrationActivation {
  std::int64_t id = 0;
  std::string sensor_id;
  std::int64_t calibration_id = 0;  // 0 = no calibration (raw only)
  std::string activated_by;
  std::int64_t utc_ns = 0;
  std::string reason;
};

// A calibration session window; raw readings of the sensor inside it are copied aside.
struct CalibrationSession {
  std::int64_t id = 0;
  std::string sensor_id;
  std::int64_t start_utc_ns = 0;
  std::int64_t end_utc_ns = 0;  // 0 while open
  std::string label;
};

struct SessionReading {
  std::int64_t session_id = 0;
  Timestamp time;
  double x_deg = 0.0;
  double y_deg = 0.0;
  std::optional<double> temperature_c;
  std::uint32_t quality = 0;
};

// A pointing epoch of a session: one per platform position (plumbctl calib session mark).
struct SessionMark {
  std::int64_t session_id = 0;
  std::int64_t seq = 0;  // 1, 2, ... in the order marked
  std::int64_t utc_ns = 0;
  std::string note;
};

// A total-station job file added to a session: its bytes and name are the provenance, and
// result_json the per-position table computed from it (docs/protocol.md calib.session.add).
struct SessionFile {
  std::int64_t id = 0;
  std::int64_t session_id = 0;
  std::string name;          // as the technician named it (no path)
  std::string format;        // "gsi" or "csv"
  std::string options_json;  // layout, omega_deg, ...
  std::string sha256;        // hex of content
  std::string content;       // the file's bytes
  std::string added_by;
  std::int64_t added_utc_ns = 0;
  std::string result_json;
};

// A background re-correction of stored samples under a calibration (calib apply
// --reprocess-from). next_utc_ns is where the next chunk starts; progress commits with the
// chunk, so a restart resumes exactly there.
struct ReprocessJob {
  std::int64_t id = 0;
  std::string sensor_id;
  std::int64_t calibration_id = 0;
  std::int64_t from_utc_ns = 0;
  std::int64_t to_utc_ns = 0;  // exclusive; the calibration's applied time
  std::int64_t next_utc_ns = 0;
  std::int64_t done_rows = 0;
  std::int64_t total_rows = 0;
  std::string state;  // "running", "done", "failed"
  std::int64_t started_utc_ns = 0;
  std::int64_t updated_utc_ns = 0;
  std::string error;
};

// New corrected values for one stored sample (re-correction of a range).
struct Recorrection {
  std::int64_t utc_ns = 0;
  std::optional<CorrectedTilt> corrected;
};

// Statistics of one axis over a bucket. std_deg is the sample standard deviation (n-1).
struct AxisStats {
  double mean_deg = 0.0;
  double min_deg = 0.0;
  double max_deg = 0.0;
  double std_deg = 0.0;
};

// One rollup bucket (a minute or an hour) or one point of a history query.
struct RollupRow {
  std::string sensor_id;
  std::int64_t period_s = 0;      // 60, 3600, or the history step for a history point
  std::int64_t start_utc_ns = 0;  // bucket start
  std::int64_t count = 0;         // samples with good raw values
  AxisStats x, y;
  std::int64_t corrected_count = 0;  // of those, samples with corrected values
  AxisStats xt, yt;
};

enum class HistorySource : std::uint8_t { raw, minute, hour };
const char* to_string(HistorySource s) noexcept;

struct History {
  HistorySource source = HistorySource::raw;
  std::int64_t step_ns = 0;
  // The buckets start at the span's first sample (not before it: docs/storage.md §5).
  std::int64_t first_utc_ns = 0;
  std::vector<RollupRow> points;
  // Per point (same index): the calibrations its corrected values were made with, ascending;
  // two or more: the point mixes calibrations. From the samples for raw rows, from the
  // activation log for rollup rows (rollups do not record a calibration).
  std::vector<std::vector<std::int64_t>> calibration_ids;
};

}  // namespace plumb::storage
