// SPDX-License-Identifier: Apache-2.0
// A simulated CAN segment: CiA 410 nodes and J1939 slope sensors playing into a CanChannel.
//
// For tests and plumbsim (docs/devices.md §5: no AF_CAN here). The simulator writes its frames
// byte by byte itself rather than through can_cia410.hpp / can_j1939.hpp, so that a codec
// bug cannot hide by sitting on both ends of the socket. CANopen nodes boot pre-operational
// (boot-up heartbeat 0x00, then 0x7F), answer SDO uploads of 0x6000/0x6010/0x6020 and
// downloads of 0x1800 sub 2/5, obey NMT, send TPDO1 on SYNC (transmission type 0x01) or on
// their event timer (0xFE/0xFF) when operational, and heartbeats. J1939 sensors send SSI or
// SSI2 every period_ms, alternating +noise / -noise around the set value.
#pragma once

#include <atomic>
#include <cstdint>
#include <mutex>
#include <thread>
#include <vector>

#include "plumb/drivers/can_frame.hpp"

namespace plumb::drivers {

class CanSensorSim {
 public:
  struct CanopenNode {
    std::uint8_t node = 1;
    std::uint16_t resolution_mdeg = 10;  // 0x6000 (0.001 deg units): 10 = 0.01 deg
    double long_deg = 0.0;
    double lateral_deg = 0.0;
    std::int64_t heartbeat_ms = 100;  // 0: none
  };
  struct J1939Sensor {
    std::uint8_t source = 0x80;
    bool ssi2 = false;
    double pitch_deg = 0.0;
    double roll_deg = 0.0;
    double noise_deg = 0.0;
    std::int64_t period_ms = 10;  // docs/devices.md §4
  };
  struct Counters {
    long syncs = 0;
    long sdo_requests = 0;
    long nmt_commands = 0;
    long tpdos = 0;
    long j1939_frames = 0;
  };

  explicit CanSensorSim(CanChannel end) : ch_(std::move(end)) {}
  ~CanSensorSim() { stop(); }
  CanSensorSim(const CanSensorSim&) = delete;
  CanSensorSim& operator=(const CanSensorSim&) = delete;

  void add(const CanopenNode& n);
  void add(const J1939Sensor& s);
  void start();
  void stop();

  // Live controls (thread-safe).
  void set_slope(std::uint8_t node, double long_deg, double lateral_deg);
  void set_pitch_roll(std::uint8_t source, double pitch_deg, double roll_deg);  // J1939
  void set_heartbeat(std::uint8_t node, bool on);
  void send_emcy(std::uint8_t node, std::uint16_t code, std::uint8_t error_register);
  void reboot(std::uint8_t node);  // boot-up heartbeat, pre-operational, defaults again
  [[nodiscard]] Counters counters() const;
  // The channel's peer has gone (EOF): the simulator thread has ended.
  [[nodiscard]] bool finished() const noexcept { return finished_.load(); }

 private:
  struct NodeState {
    CanopenNode cfg;
    std::uint8_t nmt = 0x7F;  // pre-operational (CiA 301 §7.2.8.3.2.1)
    std::uint8_t tx_type = 0x01;
    std::uint16_t event_timer_ms = 0;
    bool heartbeat_on = true;
    bool boot_pending = true;
    std::int64_t next_heartbeat = 0;
    std::int64_t next_event = 0;
  };
  struct J1939State {
    J1939Sensor cfg;
    std::int64_t next = 0;
    bool plus = true;
  };

  void run();
  void handle(const CanFrame& f);
  void handle_sdo(NodeState& n, const CanFrame& f);
  void send_tpdo(NodeState& n);
  void send(const CanFrame& f);
  std::int64_t tick(std::int64_t now);  // periodic frames; returns the next due time

  CanChannel ch_;
  mutable std::mutex mu_;
  std::vector<NodeState> nodes_;
  std::vector<J1939State> j1939_;
  Counters counters_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> finished_{false};
  std::thread thread_;
};

}  // namespace plumb::drivers
