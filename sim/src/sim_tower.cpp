// SPDX-License-Identifier: Apache-2.0
// The simulated tower: one SimBus or SimCanBus per configured bus, and the calibration rig
// attached to its sensor (sim_bus.hpp).
#include <fmt/format.h>
#include <unistd.h>

#include <filesystem>

#include "plumb/sim/sim_bus.hpp"
#include "plumb/time.hpp"

namespace plumb::sim {

Result<std::unique_ptr<SimTower>> SimTower::create(const TowerSpec& spec,
                                                   const std::string& link_dir) {
  if (!link_dir.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(link_dir, ec);  // --link-dir may name a new folder
    if (ec) {
      return fail(Errc::io_error, fmt::format("--link-dir {}: {}", link_dir, ec.message()));
    }
  }
  auto tower = std::make_unique<SimTower>();
  for (std::size_t i = 0; i < spec.buses.size(); ++i) {
    const auto& b = spec.buses[i];
    std::string link;
    if (!link_dir.empty()) link = link_dir + "/" + b.name;
    if (is_can_bus(b)) {
      if (link.empty()) link = fmt::format("/tmp/plumbsim-{}-{}", ::getpid(), b.name);
      auto can = SimCanBus::create(b, spec.seed + 1000003 * i, link);
      if (!can) return unexpected(can.error());
      tower->can_buses_.push_back(std::move(*can));
      continue;
    }
    auto bus = SimBus::create(b, spec.seed + 1000003 * i, link);
    if (!bus) return unexpected(bus.error());
    tower->buses_.push_back(std::move(*bus));
  }
  if (spec.calibration) {
    tower->rig_ = std::make_shared<CalibrationRig>(*spec.calibration, spec.seed);
    bool attached = false;
    for (auto& b : tower->buses_)
      attached = b->attach_rig(spec.calibration->sensor, tower->rig_) || attached;
    if (!attached)
      return fail(Errc::invalid_argument,
                  fmt::format("calibration.sensor '{}': the rig needs a sensor on a serial bus",
                              spec.calibration->sensor));
  }
  return tower;
}

void SimTower::start() {
  if (rig_) rig_->start(monotonic_ns(), utc_ns());
  for (auto& b : buses_) b->start();
  for (auto& b : can_buses_) b->start();
}
void SimTower::stop() {
  for (auto& b : buses_) b->stop();
  for (auto& b : can_buses_) b->stop();
}

}  // namespace plumb::sim
