// SPDX-License-Identifier: Apache-2.0
// plumbctl status's exit code from the daemon's `status` reply, Nagios-style (README,
// docs/protocol.md "plumbctl exit codes"): 0 ok, 1 warning (a sensor degraded, an alarm
// level warning), 2 critical (a sensor faulted, storage faulted, a stalled thread, an alarm).
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace plumbctl {

enum StatusExit : int { kStatusOk = 0, kStatusWarning = 1, kStatusCritical = 2 };

struct StatusVerdict {
  int exit_code = kStatusOk;
  std::vector<std::string> reasons;  // why not 0, for people ("1 sensor faulted")
};

// `result` is the reply's "result" object. Reads health.{degraded, faulted, storage_state,
// scheduler_alive, writer_alive} and, when present, alarms.{alarm, warn} (counts).
StatusVerdict status_verdict(const nlohmann::ordered_json& result);

}  // namespace plumbctl
