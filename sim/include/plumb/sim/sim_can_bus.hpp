// SPDX-License-Identifier: Apache-2.0
// One simulated CAN segment: CiA 410 nodes or J1939 slope sensors behind a unix socket.
//
// docs/devices.md §5: this kernel has no AF_CAN, so a simulated segment is an AF_UNIX
// SOCK_SEQPACKET listener at a path, carrying struct can_frame records; plumbd and
// `plumbctl probe` reach it as interface "unix:PATH" (drivers::CanChannel::open). Every
// client that connects gets its own drivers::CanSensorSim playing the bus's sensors (a
// CANopen node boots, answers SDO, obeys NMT, sends TPDO1 on SYNC or its event timer, and
// heartbeats; a J1939 sensor sends SSI or SSI2 every 10 ms). The values follow the
// scenario's truth (scenario.hpp: tilt, mounting, device axes), refreshed every
// kUpdatePeriodMs, plus the sensor's noise.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "plumb/drivers/can_frame.hpp"
#include "plumb/drivers/can_sim.hpp"
#include "plumb/result.hpp"
#include "plumb/sim/scenario.hpp"

namespace plumb::sim {

// True when a bus spec is a CAN segment: protocol "canopen" / "j1939", or no protocol and
// CAN presets (cia410, j1939-ssi, j1939-ssi2).
bool is_can_bus(const BusSpec& spec);

class SimCanBus {
 public:
  static constexpr std::int64_t kUpdatePeriodMs = 50;

  // Validates the spec (CAN presets of one protocol, node ids 1..127 per CiA 301 or source
  // addresses 0..253 per J1939-81, unique) and listens at `path` (a stale socket there is
  // replaced).
  static Result<std::unique_ptr<SimCanBus>> create(BusSpec spec, std::uint64_t seed,
                                                   std::string path);
  ~SimCanBus();
  SimCanBus(const SimCanBus&) = delete;
  SimCanBus& operator=(const SimCanBus&) = delete;

  void start();
  void stop();

  [[nodiscard]] const std::string& path() const noexcept { return path_; }
  [[nodiscard]] std::string interface() const { return "unix:" + path_; }
  [[nodiscard]] const BusSpec& spec() const noexcept { return spec_; }
  [[nodiscard]] const std::string& protocol() const noexcept { return protocol_; }
  [[nodiscard]] long clients_accepted() const noexcept { return accepted_.load(); }
  [[nodiscard]] Truth truth(std::size_t sensor, std::int64_t utc_ns) const;

 private:
  struct Sensor {
    SensorSpec spec;
    int address = 0;
    bool ssi2 = false;
    std::mt19937_64 rng;
  };

  SimCanBus() = default;
  void run();
  void add_client(drivers::CanChannel channel);
  void update(drivers::CanSensorSim& sim, bool initial, std::int64_t utc_ns);

  BusSpec spec_;
  std::string protocol_;
  std::string path_;
  std::vector<Sensor> sensors_;
  UniqueFd listener_;
  std::int64_t start_utc_ns_ = 0;

  std::mutex mu_;  // guards sims_
  std::vector<std::unique_ptr<drivers::CanSensorSim>> sims_;
  std::atomic<long> accepted_{0};
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace plumb::sim
