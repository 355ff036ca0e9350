// SPDX-License-Identifier: Apache-2.0
// Test support: plumbsim playing the calibration rig (sim/README.md, sim/scenarios/calib14.json)
// for the end-to-end calibration tests, and the plumbd.toml that polls its sensor.
#pragma once

#include <chrono>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "process_util.hpp"

namespace plumb::testing {

// The rig of `calib14_path` at 115200 baud, made fast: move_s + settle_s = 2.5 s, so that
// consecutive positions are at least 2 s apart in the job's whole-second block times
// (WI 560), and pointings 0.15 s apart, those of one position at most 1 s apart, so that
// `--group-gap 1.5` groups by file times (the default 120 s gap must refuse the file). Only
// the first `positions` positions when `positions` > 0.
nlohmann::json fast_calib_scenario(const std::string& calib14_path, int positions = 0);

// plumbd.toml for the rig: tower "rig" with level L1, bus0 on dir/bus/bus0 (kBusTimings),
// sensor cal1 (JingYan, address 1) polled every 100 ms, storage on dir/state/plumb.db
// (batch_max_ms = 100), the socket dir/plumbd.sock, and [calibration] settled_window_s = 1.2,
// sensor_noise_deg = 0.008.
std::string calib_rig_config_toml(const TempDir& dir);

// plumbsim on dir/scenario.json with its buses under dir/bus, its job file dir/job.gsi and its
// truth dir/truth.json; its stdin is the fifo dir/ctl, held open read-write here so that
// plumbsim never sees EOF. Output in dir/sim.out and dir/sim.err. Creates dir/state and
// dir/bus.
class CalibRigSim {
 public:
  explicit CalibRigSim(const TempDir& dir,
                       std::chrono::milliseconds ready_within = std::chrono::seconds(20));
  ~CalibRigSim();
  CalibRigSim(const CalibRigSim&) = delete;
  CalibRigSim& operator=(const CalibRigSim&) = delete;
  // The fifo made and opened, and plumbsim printed its line for bus0.
  [[nodiscard]] bool ready() const { return ready_; }
  // Sends `next` (the platform goes to the next position); false when it cannot be written.
  bool next() const;
  // Waits for the `observed` event of position `k` (1-based) on plumbsim's stdout.
  [[nodiscard]] bool wait_observed(int k, std::chrono::milliseconds within) const;
  // Closes the control fifo (plumbsim sees EOF).
  void close_control();
  [[nodiscard]] std::string out() const { return read_file(out_path_); }
  [[nodiscard]] std::string err() const { return read_file(err_path_); }

 private:
  std::string out_path_;
  std::string err_path_;
  std::string gsi_path_;
  std::unique_ptr<Child> child_;
  int ctl_ = -1;
  bool ready_ = false;
};

}  // namespace plumb::testing
