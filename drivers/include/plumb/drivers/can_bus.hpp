// SPDX-License-Identifier: Apache-2.0
// CAN buses behind the driver seam: CANopen CiA 410 and J1939 slope sensors over a CanChannel.
//
// The poller calls Bus::poll(index, deadline) as for a serial bus; a CAN bus answers from
// the frames the sensors push:
// - "canopen" (driver "cia410", address = node id 1..127): on the first poll of a node (and
//   again after it reboots: a boot-up heartbeat) the bus reads the resolution 0x6000 by SDO,
//   optionally configures TPDO1 (0x1800 sub 2 transmission type, sub 5 event timer) and sends
//   NMT start. In sync mode every poll that finds no fresh TPDO1 of its node sends SYNC, so
//   the bus is the SYNC producer at the poll rate; in event-timer mode the device sends
//   TPDO1 every event_timer_ms by itself. Heartbeats are monitored (a lost heartbeat or a
//   node that left operational fails the poll with the reason) and every EMCY fails one poll
//   with its code. x_deg = slope long (0x6010), y_deg = slope lateral (0x6020).
// - "j1939" (drivers "j1939-ssi" / "j1939-ssi2", address = source address): the sensors send
//   every 10 ms; each poll returns the mean of the frames since the previous poll of that
//   sensor with their standard deviation (kQualityAveraged), so the poll interval is the
//   output rate. x_deg = pitch, y_deg = roll (device axes, docs/devices.md §4).
// Frames of other nodes / source addresses are filtered out (kernel filters on CAN_RAW).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "plumb/drivers/can_frame.hpp"
#include "plumb/drivers/driver.hpp"

namespace plumb::drivers {

inline constexpr std::string_view kProtocolCanopen = "canopen";
inline constexpr std::string_view kProtocolJ1939 = "j1939";
inline constexpr std::string_view kDriverCia410 = "cia410";
inline constexpr std::string_view kDriverJ1939Ssi = "j1939-ssi";
inline constexpr std::string_view kDriverJ1939Ssi2 = "j1939-ssi2";

enum class TpdoTrigger : std::uint8_t { sync, event_timer };

struct CanBusOptions {
  std::string protocol;  // kProtocolCanopen or kProtocolJ1939
  // e.g. can0 (CAN_RAW), or unix:PATH for a simulated segment (plumbsim); ignored when a
  // channel is handed to make_can_bus.
  std::string interface;
  // CANopen
  TpdoTrigger trigger = TpdoTrigger::sync;
  std::int64_t event_timer_ms = 1000;     // event_timer mode: written to 0x1800 sub 5
  bool configure_tpdo = true;             // write 0x1800 sub 2 (and sub 5) at set-up
  std::int64_t sdo_timeout_ms = 100;      // per SDO exchange, within the poll deadline
  std::int64_t heartbeat_timeout_ms = 0;  // 0: heartbeats not monitored
};

// The protocol family of a CAN driver name, or invalid_config naming the valid ones.
DriverResult<std::string> can_protocol_of(std::string_view driver);

// A closed bus. With a valid `channel` (a socketpair end, a replay) the bus uses it instead
// of opening a CAN_RAW socket on options.interface.
DriverResult<std::unique_ptr<Bus>> make_can_bus(const CanBusOptions& options,
                                                CanChannel channel = {});

}  // namespace plumb::drivers
