// SPDX-License-Identifier: Apache-2.0
// One simulated RS-485 bus: a pseudo-terminal whose far end answers as the configured
// sensors do, with scenario values, faults, line timing, ground truth and a capture.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "plumb/result.hpp"
#include "plumb/sim/calibration_rig.hpp"
#include "plumb/sim/devices.hpp"
#include "plumb/sim/scenario.hpp"
#include "plumb/sim/sim_can_bus.hpp"
#include "plumb/time.hpp"
#include "plumb/unique_fd.hpp"

namespace plumb::sim {

// One request the simulator saw and what it did about it.
struct Exchange {
  std::int64_t utc_ns = 0;
  std::int64_t mono_ns = 0;
  std::string bus;
  std::string sensor_id;
  int address = 0;
  FaultKind fault = FaultKind::none;
  bool replied = false;
  bool config_command = false;  // a non-read command (zero, address, baud, write)
  Truth truth;
  DeviceValues reported;  // with noise, before the device's quantisation
};

class SimBus {
 public:
  // Validates the spec (one protocol family per bus, unique addresses, known presets) and
  // opens the pty; link_path (may be empty) becomes a symlink to the slave side.
  static Result<std::unique_ptr<SimBus>> create(BusSpec spec, std::uint64_t seed,
                                                std::string link_path = {});
  ~SimBus();
  SimBus(const SimBus&) = delete;
  SimBus& operator=(const SimBus&) = delete;

  void start();
  void stop();

  // The path a client opens: the link when one was asked for, else the pty slave.
  [[nodiscard]] std::string path() const;
  [[nodiscard]] std::string slave_path() const;
  [[nodiscard]] const BusSpec& spec() const noexcept { return spec_; }

  // Test hooks: the next `count` requests to `address` get `kind`.
  void inject(int address, FaultKind kind, long count);
  // Sets the tilt mode and unit registers of the JingYan device at `address` (a technician
  // reconfiguring it, or a replacement set up otherwise); false when there is none.
  bool set_jingyan_setup(int address, int mode, int unit);
  // Pulls the plug for duration_ms (the pty disappears, then a new one is linked).
  void disconnect_for(double duration_ms);

  // Called on the bus thread for every request (the program writes the truth log with it).
  void on_exchange(std::function<void(const Exchange&)> fn);
  // Raw bytes in both directions: (mono_ns, utc_ns, is_tx, bytes). Set before start().
  void on_bytes(
      std::function<void(std::int64_t, std::int64_t, bool, const std::vector<std::uint8_t>&)> fn);

  [[nodiscard]] std::vector<Exchange> exchanges() const;  // the last 10000
  [[nodiscard]] long requests_to(int address) const;
  [[nodiscard]] long config_commands() const;
  [[nodiscard]] Truth truth(std::size_t sensor, std::int64_t utc_ns) const;

  // Puts sensor `sensor_id` on the calibration rig (before start()): its tilt and
  // temperature then follow the rig's platform. false when no such sensor is on this bus.
  bool attach_rig(const std::string& sensor_id, std::shared_ptr<const CalibrationRig> rig);

 private:
  struct Sensor {
    SensorSpec spec;
    DeviceProfile profile;
    int address = 0;
    std::mt19937_64 rng;
    long requests = 0;
    FaultKind manual_kind = FaultKind::none;
    long manual_left = 0;
    bool stuck = false;
    DeviceValues stuck_values;
    std::shared_ptr<const CalibrationRig> rig;
  };
  [[nodiscard]] Truth truth_of(const Sensor& s, std::int64_t utc_ns, std::int64_t mono_ns,
                               double t_s) const;

  SimBus() = default;
  Status open_pty();
  void close_pty() noexcept;
  void run();
  void handle_modbus(std::vector<std::uint8_t>& buf);
  void handle_bcd(std::vector<std::uint8_t>& buf);
  void answer(Sensor& s, std::size_t request_bytes, std::uint8_t cmd_or_fn, std::uint16_t start,
              std::uint16_t count, bool config_command, MonoTime rx);
  FaultKind pick_fault(Sensor& s, double t_s);
  void send(std::vector<std::uint8_t> bytes, MonoTime due);
  [[nodiscard]] Nanos char_time() const noexcept;  // one character on the line
  [[nodiscard]] bool sleep_until(MonoTime until);  // false when stopping

  BusSpec spec_;
  Family family_ = Family::modbus;
  std::vector<Sensor> sensors_;
  std::string link_path_;
  std::uint64_t seed_ = 1;
  std::mt19937_64 bus_rng_;

  mutable std::mutex mu_;  // guards the members below and the pty paths
  UniqueFd master_;
  UniqueFd slave_hold_;  // keeps the slave side open so client re-opens see a live tty
  std::string slave_path_;
  std::vector<Exchange> log_;
  long config_commands_ = 0;
  double pending_disconnect_ms_ = 0.0;

  std::function<void(const Exchange&)> on_exchange_;
  std::function<void(std::int64_t, std::int64_t, bool, const std::vector<std::uint8_t>&)> on_bytes_;
  MonoTime start_mono_{};
  std::int64_t start_utc_ns_ = 0;
  MonoTime wire_free_{};  // the line is silent from here (byte timing)
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

// Every bus of a tower, created and started together. A CAN bus listens at
// link_dir/<name> (or, without a link dir, at /tmp/plumbsim-<pid>-<name>).
class SimTower {
 public:
  static Result<std::unique_ptr<SimTower>> create(const TowerSpec& spec,
                                                  const std::string& link_dir);
  void start();
  void stop();
  [[nodiscard]] std::vector<std::unique_ptr<SimBus>>& buses() noexcept { return buses_; }
  [[nodiscard]] std::vector<std::unique_ptr<SimCanBus>>& can_buses() noexcept { return can_buses_; }
  // The calibration rig of the scenario's `calibration` block (nullptr without one).
  [[nodiscard]] CalibrationRig* rig() noexcept { return rig_.get(); }

 private:
  std::shared_ptr<CalibrationRig> rig_;
  std::vector<std::unique_ptr<SimBus>> buses_;
  std::vector<std::unique_ptr<SimCanBus>> can_buses_;
};

}  // namespace plumb::sim
