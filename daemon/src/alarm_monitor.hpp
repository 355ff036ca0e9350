// SPDX-License-Identifier: Apache-2.0
// The daemon's side of the alarms (docs/alarms.md): feeds plumb::alarms::Engine with the
// pipeline's samples and tower snapshots, stores every change (state row and event in one
// writer transaction) and hands it to the on_alarm hook. Private to plumb::daemon.
//
// Threads: the pipeline thread feeds and evaluates; the socket loop lists and acknowledges;
// a worker sets the reference after tower.set_reference. One mutex guards the engine; it is
// taken after the Runtime's own lock, never before it. Nothing here waits on the disk (alarms.ack's
// reply waits on a worker, alarm_requests.hpp).
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <future>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "alarm_hook.hpp"
#include "plumb/alarms/engine.hpp"
#include "plumb/config/config.hpp"
#include "plumb/daemon/pipeline.hpp"
#include "plumb/result.hpp"
#include "plumb/storage/types.hpp"
#include "plumb/storage/writer.hpp"
#include "plumb/time.hpp"

namespace plumb::daemon {

// One alarm as the `alarms` method reports it (a copy, safe across a reload).
struct AlarmRow {
  alarms::AlarmSpec spec;
  alarms::AlarmStatus status;
  double limit = 0.0;
  bool suspect = false;
};

// alarms.ack: the acknowledged alarm, and the writer's answer for its state row and event
// (the reply waits for it: docs/alarms.md "Acknowledging").
struct AlarmAck {
  AlarmRow row;
  std::future<storage::SqlStatus> stored;
};

class AlarmMonitor {
 public:
  // emit: stores an event from a thread that does not hold the writer (the hook's worker).
  AlarmMonitor(const config::Config& cfg, MonoTime now, std::function<void(storage::Event)> emit);
  ~AlarmMonitor();

  // At start: the stored states (a restart goes on from them, no event) and the tower's
  // reference epoch, from a read connection on db_path. Problems are logged.
  void load(const std::filesystem::path& db_path, const config::Config& cfg);
  // A reload: alarms keep their state by id (and kind); the hook takes the new settings.
  void reconfigure(const config::Config& cfg, MonoTime now);
  // tower.set_reference stored a reference (or at start): nullopt for none.
  void set_reference(const std::optional<storage::TowerReference>& ref, const config::Config& cfg);

  // t: when the sample was polled / the snapshot's instant.
  void on_sample(const storage::Sample& sample, MonoTime t);
  void on_tower(const TowerSnapshot& snap, MonoTime t);
  // True when a structural alarm is configured (the tower snapshot is worth computing).
  [[nodiscard]] bool wants_tower() const;
  // Evaluates when values came since the last evaluation or a deadline passed; every change
  // goes to the writer and the hook.
  void evaluate(MonoTime now, storage::Writer& writer);
  // When to evaluate again without new values (strictly after `now`); nullopt: none pending.
  [[nodiscard]] std::optional<MonoTime> deadline(MonoTime now) const;

  // alarms.ack: the change, in memory at once and given to the writer like the others; the
  // error message says why not.
  Result<AlarmAck> acknowledge(const std::string& id, const std::string& who,
                               const std::string& reason, storage::Writer& writer);
  [[nodiscard]] std::vector<AlarmRow> list() const;
  [[nodiscard]] alarms::Counts counts() const;
  [[nodiscard]] bool has_reference() const;
  // Tests: waits until the hook has nothing queued or running.
  bool hook_idle_within(std::int64_t timeout_ms);

 private:
  void build(const config::Config& cfg, MonoTime now);
  std::unique_ptr<AlarmHook> make_hook(const alarms::HookSettings& settings);
  std::future<storage::SqlStatus> record(const alarms::AlarmEvent& ev, storage::Writer& writer);
  void apply_reference_locked(const config::Config& cfg);

  std::function<void(storage::Event)> emit_;
  mutable std::mutex mu_;
  std::unique_ptr<alarms::Engine> engine_;
  std::unique_ptr<AlarmHook> hook_;
  std::optional<storage::TowerReference> reference_;
  Nanos max_age_{0};
  MonoTime last_eval_{};
  bool fresh_values_ = false;
};

// The event detail (docs/alarms.md "Events"): {"id","kind","state","previous_state","value",
// "limit","unit","level"?,"sensor"?}, plus acknowledged_by and reason for an acknowledgement.
std::string alarm_event_detail(const alarms::AlarmSpec& spec, const alarms::Change& change,
                               const alarms::AlarmStatus& status);
// The hook's environment for a change (PLUMB_ALARM_ID, ...).
HookRun alarm_hook_run(const alarms::AlarmSpec& spec, const alarms::Change& change);
// The event kind of a change: raised, cleared or acknowledged.
storage::EventKind alarm_event_kind(alarms::ChangeKind k);
// The stored state after a change (status: the alarm's status after it; limit: the limit in
// force), written with the change's event in one transaction.
storage::AlarmStateRow alarm_state_row(const alarms::AlarmSpec& spec,
                                       const alarms::AlarmStatus& status,
                                       const alarms::Change& change, double limit);
// A stored state read back at start; nullopt for a severity this build does not know.
std::optional<alarms::AlarmStatus> alarm_status_of(const storage::AlarmStateRow& row);

}  // namespace plumb::daemon
