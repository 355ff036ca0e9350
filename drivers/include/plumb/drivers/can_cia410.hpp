// SPDX-License-Identifier: Apache-2.0
// Pure CANopen codecs for CiA 410 inclinometers: NMT, SYNC, SDO, TPDO1, heartbeat, EMCY.
//
// Sources: docs/devices.md §3 (CiA 410 objects, predefined COB-IDs, SDO command bytes, NMT
// commands) and CiA 301 v4.2 for what §3 does not list (heartbeat states §7.2.8.3.2.1, the
// EMCY layout §7.2.7.3.1, the expedited upload without size 0x42 and SDO abort codes
// §7.2.4.3.17). Standard 11-bit identifiers only: COB-ID = function code + node id.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>

#include "plumb/drivers/can_frame.hpp"
#include "plumb/drivers/driver.hpp"

namespace plumb::drivers::canopen {

// Predefined connection set (docs/devices.md §3, CiA 301 §7.3.5).
inline constexpr std::uint32_t kCobNmt = 0x000;
inline constexpr std::uint32_t kCobSync = 0x080;
inline constexpr std::uint32_t kCobEmcy = 0x080;       // + node
inline constexpr std::uint32_t kCobTpdo1 = 0x180;      // + node
inline constexpr std::uint32_t kCobTpdo2 = 0x280;      // + node
inline constexpr std::uint32_t kCobSdoTx = 0x580;      // + node: server (device) -> client
inline constexpr std::uint32_t kCobSdoRx = 0x600;      // + node: client -> server (device)
inline constexpr std::uint32_t kCobHeartbeat = 0x700;  // + node
inline constexpr std::uint32_t kFunctionMask = 0x780;
inline constexpr std::uint32_t kNodeMask = 0x07F;
inline constexpr std::uint8_t kMaxNode = 127;  // CiA 301: node ids 1..127

// NMT commands (docs/devices.md §3).
enum class NmtCommand : std::uint8_t {
  start = 0x01,
  stop = 0x02,
  pre_operational = 0x80,
  reset_node = 0x81,
  reset_communication = 0x82,
};

// Heartbeat / NMT states (CiA 301 §7.2.8.3.2.1).
enum class NmtState : std::uint8_t {
  boot_up = 0x00,
  stopped = 0x04,
  operational = 0x05,
  pre_operational = 0x7F,
};
const char* to_string(NmtState s) noexcept;

// SDO command bytes (docs/devices.md §3; 0x42 from CiA 301 §7.2.4.3.3).
inline constexpr std::uint8_t kSdoUploadRequest = 0x40;
inline constexpr std::uint8_t kSdoUploadReply4 = 0x43;
inline constexpr std::uint8_t kSdoUploadReplyUnsized = 0x42;
inline constexpr std::uint8_t kSdoUploadReply2 = 0x4B;
inline constexpr std::uint8_t kSdoUploadReply1 = 0x4F;
inline constexpr std::uint8_t kSdoDownload4 = 0x23;
inline constexpr std::uint8_t kSdoDownload2 = 0x2B;
inline constexpr std::uint8_t kSdoDownload1 = 0x2F;
inline constexpr std::uint8_t kSdoDownloadAck = 0x60;
inline constexpr std::uint8_t kSdoAbort = 0x80;
// SDO abort codes used here (CiA 301 §7.2.4.3.17).
inline constexpr std::uint32_t kAbortNoObject = 0x06020000;    // object does not exist
inline constexpr std::uint32_t kAbortNoSubindex = 0x06090011;  // sub-index does not exist
inline constexpr std::uint32_t kAbortReadOnly = 0x06010002;    // attempt to write read-only

// CiA 410 objects (docs/devices.md §3) and the PDO communication parameters (CiA 301 §7.5.2.35).
inline constexpr std::uint16_t kObjResolution = 0x6000;   // u16, in 0.001 deg
inline constexpr std::uint16_t kObjSlopeLong16 = 0x6010;  // i16
inline constexpr std::uint16_t kObjSlopeLateral16 = 0x6020;
inline constexpr std::uint16_t kObjTpdo1Comm =
    0x1800;  // sub 2 transmission type, sub 5 event timer
inline constexpr std::uint8_t kTpdoSubTransmissionType = 2;
inline constexpr std::uint8_t kTpdoSubEventTimer = 5;        // u16, ms
inline constexpr std::uint8_t kTransmissionSync = 0x01;      // on every SYNC (docs/devices.md §3)
inline constexpr std::uint8_t kTransmissionEventMfr = 0xFE;  // timed (docs/devices.md §3)
inline constexpr std::uint8_t kTransmissionEventProfile = 0xFF;
inline constexpr double kResolutionUnitDeg = 0.001;  // 0x6000 counts (docs/devices.md §3)

CanFrame encode_nmt(NmtCommand command, std::uint8_t node);  // node 0: all nodes
CanFrame encode_sync();
CanFrame encode_sdo_upload(std::uint8_t node, std::uint16_t index, std::uint8_t sub);
// size 1, 2 or 4 bytes.
CanFrame encode_sdo_download(std::uint8_t node, std::uint16_t index, std::uint8_t sub,
                             std::uint32_t value, std::size_t size);

struct SdoReply {
  enum class Kind : std::uint8_t { upload, download_ack, abort } kind = Kind::upload;
  std::uint32_t value = 0;       // upload: the value (little endian in the frame)
  std::size_t size = 0;          // upload: 1, 2, 4 (0x42: 4, size not indicated)
  std::uint32_t abort_code = 0;  // abort
};
// The reply of `node` to a request for index/sub. wrong_address for another node's reply,
// framing for a short frame, an unknown command byte or another object.
DriverResult<SdoReply> decode_sdo_reply(const CanFrame& f, std::uint8_t node, std::uint16_t index,
                                        std::uint8_t sub);
std::string describe_abort(std::uint32_t code);

struct Slope {
  double long_deg = 0.0;     // 0x6010, device x
  double lateral_deg = 0.0;  // 0x6020, device y
};
// TPDO1 with the factory mapping (bytes 0-1 0x6010, 2-3 0x6020, little endian, i16 scaled by
// 0x6000: docs/devices.md §3). resolution_mdeg is the 0x6000 value (1, 10, 100, 1000).
DriverResult<Slope> decode_tpdo1(const CanFrame& f, std::uint8_t node,
                                 std::uint16_t resolution_mdeg);
// The inverse, for simulators and test frames (rounds to the nearest count; out_of_range
// when a value does not fit an i16).
DriverResult<CanFrame> encode_tpdo1(std::uint8_t node, std::uint16_t resolution_mdeg,
                                    const Slope& slope);

DriverResult<NmtState> decode_heartbeat(const CanFrame& f, std::uint8_t node);
CanFrame encode_heartbeat(std::uint8_t node, NmtState state);

struct Emergency {
  std::uint16_t code = 0;           // 0x0000: error reset / no error (CiA 301 §7.2.7.3.1)
  std::uint8_t error_register = 0;  // object 0x1001
  std::array<std::uint8_t, 5> vendor{};
};
DriverResult<Emergency> decode_emcy(const CanFrame& f, std::uint8_t node);
CanFrame encode_emcy(std::uint8_t node, const Emergency& e);

// Function code and node of a standard frame (0x180 + 5 -> {0x180, 5}).
struct CobId {
  std::uint32_t function = 0;
  std::uint8_t node = 0;
};
CobId split_cob_id(std::uint32_t id) noexcept;

}  // namespace plumb::drivers::canopen
