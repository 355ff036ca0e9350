// SPDX-License-Identifier: Apache-2.0
// The on_alarm notification hook (docs/alarms.md "Hook"): a program run once per alarm event
// with the alarm in PLUMB_ALARM_* environment variables, from a worker thread of its own.
//
// push() never blocks (the pipeline thread calls it): the queue is bounded (on_alarm_queue)
// and drops its oldest run when full. Each run is killed (SIGKILL) after on_alarm_timeout_s.
// A failed spawn, a non-zero exit, a signal, a timeout and a dropped run are reported
// through `report` (stored as alarm_hook_failed events by the caller). Private to
// plumb::daemon.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "plumb/alarms/spec.hpp"

namespace plumb::daemon {

// One run: the variables it gets (name -> value), plus the alarm id for messages.
struct HookRun {
  std::string alarm_id;
  std::vector<std::pair<std::string, std::string>> env;  // PLUMB_ALARM_ID, ...
};

class AlarmHook {
 public:
  // report(alarm_id, message): a failure, from the worker thread or from push().
  AlarmHook(alarms::HookSettings settings,
            std::function<void(const std::string&, const std::string&)> report);
  ~AlarmHook();  // stop(): waits for a running program (at most its timeout)
  AlarmHook(const AlarmHook&) = delete;
  AlarmHook& operator=(const AlarmHook&) = delete;

  void push(HookRun run);
  // Waits (tests, stop) until the queue is empty and nothing runs, or timeout_ms passes.
  bool idle_within(std::int64_t timeout_ms);
  void stop();
  [[nodiscard]] const alarms::HookSettings& settings() const noexcept { return settings_; }

 private:
  void run_loop();
  // Runs one program to its end or its timeout; "" on success, else what went wrong.
  std::string run_one(const HookRun& run);

  alarms::HookSettings settings_;
  std::function<void(const std::string&, const std::string&)> report_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<HookRun> queue_;
  bool running_ = false;
  bool stop_ = false;
  std::thread thread_;
};

}  // namespace plumb::daemon
