// SPDX-License-Identifier: Apache-2.0
// CANopen CiA 410 frame codecs (docs/devices.md §3, CiA 301 v4.2).
#include "plumb/drivers/can_cia410.hpp"

#include <fmt/format.h>

#include <cmath>

#include "plumb/enum_names.hpp"

namespace plumb::drivers::canopen {

constexpr EnumName<NmtState> kNmtStateNames[] = {
    {NmtState::boot_up, "boot-up"},
    {NmtState::stopped, "stopped"},
    {NmtState::operational, "operational"},
    {NmtState::pre_operational, "pre-operational"},
};

const char* to_string(NmtState s) noexcept { return name_of(kNmtStateNames, s, "unknown"); }

namespace {

CanFrame std_frame(std::uint32_t id, std::initializer_list<std::uint8_t> bytes) {
  return make_frame(id, false, std::span(bytes.begin(), bytes.size()));
}

std::uint16_t le16(const CanFrame& f, std::size_t at) {
  return static_cast<std::uint16_t>(f.data[at] | (f.data[at + 1] << 8));
}

DriverStatus expect_from(const CanFrame& f, std::uint32_t function, std::uint8_t node,
                         std::size_t min_len, const char* what) {
  if (f.extended || f.rtr)
    return driver_fail(DriverErrc::framing, fmt::format("{}: not a standard data frame", what));
  const auto c = split_cob_id(f.id);
  if (c.function != function)
    return driver_fail(
        DriverErrc::framing,
        fmt::format("{}: COB-ID 0x{:03X} is not function 0x{:03X}", what, f.id, function));
  if (c.node != node)
    return driver_fail(DriverErrc::wrong_address,
                       fmt::format("{}: from node {}, expected node {}", what, c.node, node));
  if (f.len < min_len)
    return driver_fail(DriverErrc::framing,
                       fmt::format("{}: {} data bytes, need {}", what, f.len, min_len));
  return {};
}

}  // namespace

CobId split_cob_id(std::uint32_t id) noexcept {
  return {id & kFunctionMask, static_cast<std::uint8_t>(id & kNodeMask)};
}

CanFrame encode_nmt(NmtCommand command, std::uint8_t node) {
  return std_frame(kCobNmt, {static_cast<std::uint8_t>(command), node});
}

CanFrame encode_sync() { return std_frame(kCobSync, {}); }

CanFrame encode_sdo_upload(std::uint8_t node, std::uint16_t index, std::uint8_t sub) {
  return std_frame(kCobSdoRx + node, {kSdoUploadRequest, static_cast<std::uint8_t>(index & 0xFF),
                                      static_cast<std::uint8_t>(index >> 8), sub, 0, 0, 0, 0});
}

CanFrame encode_sdo_download(std::uint8_t node, std::uint16_t index, std::uint8_t sub,
                             std::uint32_t value, std::size_t size) {
  const std::uint8_t cmd = size == 1 ? kSdoDownload1 : size == 2 ? kSdoDownload2 : kSdoDownload4;
  const auto b = [&](int k) {
    return static_cast<std::size_t>(k) < size ? static_cast<std::uint8_t>(value >> (8 * k))
                                              : std::uint8_t{0};
  };
  return std_frame(kCobSdoRx + node,
                   {cmd, static_cast<std::uint8_t>(index & 0xFF),
                    static_cast<std::uint8_t>(index >> 8), sub, b(0), b(1), b(2), b(3)});
}

DriverResult<SdoReply> decode_sdo_reply(const CanFrame& f, std::uint8_t node, std::uint16_t index,
                                        std::uint8_t sub) {
  if (auto s = expect_from(f, kCobSdoTx, node, 8, "SDO reply"); !s) return unexpected(s.error());
  const std::uint16_t got_index = le16(f, 1);
  const std::uint8_t got_sub = f.data[3];
  if (got_index != index || got_sub != sub)
    return driver_fail(DriverErrc::framing,
                       fmt::format("SDO reply for 0x{:04X}:{}, asked 0x{:04X}:{}", got_index,
                                   got_sub, index, sub));
  const std::uint32_t v =
      static_cast<std::uint32_t>(f.data[4]) | (static_cast<std::uint32_t>(f.data[5]) << 8) |
      (static_cast<std::uint32_t>(f.data[6]) << 16) | (static_cast<std::uint32_t>(f.data[7]) << 24);
  SdoReply r;
  switch (f.data[0]) {
    case kSdoUploadReply4:
    case kSdoUploadReplyUnsized:
      r.size = 4;
      r.value = v;
      return r;
    case kSdoUploadReply2:
      r.size = 2;
      r.value = v & 0xFFFF;
      return r;
    case kSdoUploadReply1:
      r.size = 1;
      r.value = v & 0xFF;
      return r;
    case kSdoDownloadAck:
      r.kind = SdoReply::Kind::download_ack;
      return r;
    case kSdoAbort:
      r.kind = SdoReply::Kind::abort;
      r.abort_code = v;
      return r;
    default:
      return driver_fail(DriverErrc::framing,
                         fmt::format("SDO reply command byte 0x{:02X} not supported", f.data[0]));
  }
}

std::string describe_abort(std::uint32_t code) {
  switch (code) {
    case kAbortNoObject:
      return "0x06020000 object does not exist";
    case kAbortNoSubindex:
      return "0x06090011 sub-index does not exist";
    case kAbortReadOnly:
      return "0x06010002 attempt to write a read-only object";
    default:
      return fmt::format("0x{:08X}", code);
  }
}

DriverResult<Slope> decode_tpdo1(const CanFrame& f, std::uint8_t node,
                                 std::uint16_t resolution_mdeg) {
  if (auto s = expect_from(f, kCobTpdo1, node, 4, "TPDO1"); !s) return unexpected(s.error());
  if (resolution_mdeg == 0)
    return driver_fail(DriverErrc::invalid_config, "resolution (0x6000) is 0");
  const double unit_deg = resolution_mdeg * kResolutionUnitDeg;
  Slope s;
  s.long_deg = static_cast<std::int16_t>(le16(f, 0)) * unit_deg;
  s.lateral_deg = static_cast<std::int16_t>(le16(f, 2)) * unit_deg;
  return s;
}

DriverResult<CanFrame> encode_tpdo1(std::uint8_t node, std::uint16_t resolution_mdeg,
                                    const Slope& slope) {
  if (resolution_mdeg == 0) return driver_fail(DriverErrc::invalid_config, "resolution is 0");
  const double unit_deg = resolution_mdeg * kResolutionUnitDeg;
  const double x = std::round(slope.long_deg / unit_deg);
  const double y = std::round(slope.lateral_deg / unit_deg);
  if (!(x >= -32768.0 && x <= 32767.0 && y >= -32768.0 && y <= 32767.0))
    return driver_fail(DriverErrc::out_of_range, "slope does not fit an i16 at this resolution");
  const auto xi = static_cast<std::uint16_t>(static_cast<std::int16_t>(x));
  const auto yi = static_cast<std::uint16_t>(static_cast<std::int16_t>(y));
  return std_frame(kCobTpdo1 + node,
                   {static_cast<std::uint8_t>(xi & 0xFF), static_cast<std::uint8_t>(xi >> 8),
                    static_cast<std::uint8_t>(yi & 0xFF), static_cast<std::uint8_t>(yi >> 8)});
}

DriverResult<NmtState> decode_heartbeat(const CanFrame& f, std::uint8_t node) {
  if (auto s = expect_from(f, kCobHeartbeat, node, 1, "heartbeat"); !s)
    return unexpected(s.error());
  const std::uint8_t state = f.data[0] & 0x7F;  // bit 7 is the toggle bit of node guarding
  switch (state) {
    case 0x00:
      return NmtState::boot_up;
    case 0x04:
      return NmtState::stopped;
    case 0x05:
      return NmtState::operational;
    case 0x7F:
      return NmtState::pre_operational;
    default:
      return driver_fail(DriverErrc::framing,
                         fmt::format("heartbeat state 0x{:02X} unknown", state));
  }
}

CanFrame encode_heartbeat(std::uint8_t node, NmtState state) {
  return std_frame(kCobHeartbeat + node, {static_cast<std::uint8_t>(state)});
}

DriverResult<Emergency> decode_emcy(const CanFrame& f, std::uint8_t node) {
  if (node == 0) return driver_fail(DriverErrc::framing, "EMCY: node 0 is SYNC");
  if (auto s = expect_from(f, kCobEmcy, node, 8, "EMCY"); !s) return unexpected(s.error());
  Emergency e;
  e.code = le16(f, 0);
  e.error_register = f.data[2];
  for (std::size_t k = 0; k < 5; ++k) e.vendor[k] = f.data[3 + k];
  return e;
}

CanFrame encode_emcy(std::uint8_t node, const Emergency& e) {
  return std_frame(
      kCobEmcy + node,
      {static_cast<std::uint8_t>(e.code & 0xFF), static_cast<std::uint8_t>(e.code >> 8),
       e.error_register, e.vendor[0], e.vendor[1], e.vendor[2], e.vendor[3], e.vendor[4]});
}

}  // namespace plumb::drivers::canopen
