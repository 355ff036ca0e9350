// SPDX-License-Identifier: Apache-2.0
#include "calib_rig.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <map>
#include <vector>

#include "tower_toml.hpp"

namespace plumb::testing {

nlohmann::json fast_calib_scenario(const std::string& calib14_path, int positions) {
  nlohmann::json sc = nlohmann::json::parse(read_file(calib14_path));
  sc["buses"][0]["baud"] = 115200;
  sc["calibration"]["move_s"] = 1.5;
  sc["calibration"]["settle_s"] = 1.0;
  sc["calibration"]["pointing_s"] = 0.15;
  if (positions > 0) {
    auto& all = sc["calibration"]["positions"];
    all.erase(all.begin() + positions, all.end());
  }
  return sc;
}

std::string calib_rig_config_toml(const TempDir& dir) {
  return tower_toml("rig") + modbus_bus_toml(dir / "bus/bus0", kBusTimings) +
         sensor_toml("cal1", 1, 100) +
         storage_socket_toml(dir / "state/plumb.db", dir / "plumbd.sock", "batch_max_ms = 100\n") +
         "[calibration]\nsettled_window_s = 1.2\nsensor_noise_deg = 0.008\n";
}

CalibRigSim::CalibRigSim(const TempDir& dir, std::chrono::milliseconds ready_within)
    : out_path_(dir / "sim.out"), err_path_(dir / "sim.err"), gsi_path_(dir / "job.gsi") {
  std::filesystem::create_directories(dir / "state");
  std::filesystem::create_directories(dir / "bus");
  if (::mkfifo((dir / "ctl").c_str(), 0600) != 0) return;
  child_ = std::make_unique<Child>(
      std::vector<std::string>{"/bin/sh", "-c",
                               "exec '" + std::string(PLUMBSIM_PATH) + "' --scenario '" +
                                   dir / "scenario.json" + "' --link-dir '" + dir / "bus" +
                                   "' --calib-gsi '" + gsi_path_ + "' --calib-truth '" +
                                   dir / "truth.json" + "' < '" + dir / "ctl" + "'"},
      std::map<std::string, std::string>{}, out_path_, err_path_);
  ctl_ = ::open((dir / "ctl").c_str(), O_RDWR);
  if (ctl_ < 0) return;
  ready_ = wait_for_text(out_path_, "\"bus\":\"bus0\"", ready_within);
}

CalibRigSim::~CalibRigSim() { close_control(); }

bool CalibRigSim::next() const { return ctl_ >= 0 && ::write(ctl_, "next\n", 5) == 5; }

bool CalibRigSim::wait_observed(int k, std::chrono::milliseconds within) const {
  return wait_for_text(out_path_,
                       "\"calibration\":\"observed\",\"gsi\":\"" + gsi_path_ +
                           "\",\"position\":" + std::to_string(k) + ",",
                       within);
}

void CalibRigSim::close_control() {
  if (ctl_ >= 0) ::close(ctl_);
  ctl_ = -1;
}

}  // namespace plumb::testing
