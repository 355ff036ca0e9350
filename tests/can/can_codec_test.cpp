// SPDX-License-Identifier: Apache-2.0
// CAN codecs byte by byte: CiA 410 (docs/devices.md §3), J1939 SSI/SSI2 (§4), candump lines (§5).
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "plumb/drivers/can_candump.hpp"
#include "plumb/drivers/can_cia410.hpp"
#include "plumb/drivers/can_frame.hpp"
#include "plumb/drivers/can_j1939.hpp"

namespace plumb::drivers {
namespace {

CanFrame std_frame(std::uint32_t id, std::vector<std::uint8_t> b) {
  return make_frame(id, false, b);
}
CanFrame ext_frame(std::uint32_t id, std::vector<std::uint8_t> b) {
  return make_frame(id, true, b);
}
std::vector<std::uint8_t> bytes(const CanFrame& f) {
  return {f.data.begin(), f.data.begin() + f.len};
}

using V = std::vector<std::uint8_t>;

TEST(CanFrameRecord, RoundTripsThroughTheKernelLayout) {
  const CanFrame f = ext_frame(0x18FF0203, {1, 2, 3, 4, 5, 6, 7, 8});
  const auto rec = to_record(f);
  // struct can_frame: can_id with CAN_EFF_FLAG (bit 31), little endian on x86; DLC at byte 4.
  EXPECT_EQ(rec[0], 0x03);
  EXPECT_EQ(rec[3], 0x98);
  EXPECT_EQ(rec[4], 8);
  EXPECT_EQ(rec[8], 1);
  auto back = from_record(rec);
  ASSERT_TRUE(back.has_value());
  EXPECT_EQ(*back, f);
  EXPECT_EQ(from_record(std::span(rec.data(), 15)).error().code, DriverErrc::framing);
  auto bad = rec;
  bad[4] = 9;  // DLC 9
  EXPECT_EQ(from_record(bad).error().code, DriverErrc::framing);
  bad = rec;
  bad[3] = 0x20;  // CAN_ERR_FLAG
  EXPECT_EQ(from_record(bad).error().code, DriverErrc::framing);
}

TEST(Cia410, RequestsAreTheLiteralFrames) {
  using namespace canopen;
  auto nmt = encode_nmt(NmtCommand::start, 5);
  EXPECT_EQ(nmt.id, 0x000u);
  EXPECT_EQ(bytes(nmt), (V{0x01, 0x05}));
  EXPECT_EQ(encode_sync().id, 0x080u);
  EXPECT_EQ(encode_sync().len, 0);
  auto up = encode_sdo_upload(5, kObjResolution, 0);
  EXPECT_EQ(up.id, 0x605u);
  EXPECT_EQ(bytes(up), (V{0x40, 0x00, 0x60, 0x00, 0, 0, 0, 0}));
  auto dl = encode_sdo_download(5, kObjTpdo1Comm, 2, 0x01, 1);
  EXPECT_EQ(bytes(dl), (V{0x2F, 0x00, 0x18, 0x02, 0x01, 0, 0, 0}));
  auto et = encode_sdo_download(5, kObjTpdo1Comm, 5, 100, 2);
  EXPECT_EQ(bytes(et), (V{0x2B, 0x00, 0x18, 0x05, 0x64, 0x00, 0, 0}));
  auto dl4 = encode_sdo_download(0x7F, 0x1017, 0, 0x12345678, 4);
  EXPECT_EQ(dl4.id, 0x67Fu);
  EXPECT_EQ(bytes(dl4), (V{0x23, 0x17, 0x10, 0x00, 0x78, 0x56, 0x34, 0x12}));
}

TEST(Cia410, SdoRepliesDecode) {
  using namespace canopen;
  auto r =
      decode_sdo_reply(std_frame(0x585, {0x4B, 0x00, 0x60, 0x00, 0x0A, 0x00, 0, 0}), 5, 0x6000, 0);
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->kind, SdoReply::Kind::upload);
  EXPECT_EQ(r->value, 10u);
  EXPECT_EQ(r->size, 2u);
  auto one = decode_sdo_reply(std_frame(0x585, {0x4F, 0x00, 0x18, 0x02, 0xFE, 0xAA, 0xBB, 0xCC}), 5,
                              0x1800, 2);
  EXPECT_EQ(one->value, 0xFEu);
  auto four =
      decode_sdo_reply(std_frame(0x585, {0x43, 0x00, 0x18, 0x02, 1, 2, 3, 4}), 5, 0x1800, 2);
  EXPECT_EQ(four->value, 0x04030201u);
  auto ack = decode_sdo_reply(std_frame(0x585, {0x60, 0x00, 0x18, 0x02, 0, 0, 0, 0}), 5, 0x1800, 2);
  EXPECT_EQ(ack->kind, SdoReply::Kind::download_ack);
  auto ab = decode_sdo_reply(std_frame(0x585, {0x80, 0x00, 0x60, 0x00, 0x00, 0x00, 0x02, 0x06}), 5,
                             0x6000, 0);
  EXPECT_EQ(ab->kind, SdoReply::Kind::abort);
  EXPECT_EQ(ab->abort_code, kAbortNoObject);
  EXPECT_NE(describe_abort(ab->abort_code).find("does not exist"), std::string::npos);
  // Wrong node, other object, short, unknown command byte.
  EXPECT_EQ(decode_sdo_reply(std_frame(0x586, {0x4B, 0x00, 0x60, 0, 10, 0, 0, 0}), 5, 0x6000, 0)
                .error()
                .code,
            DriverErrc::wrong_address);
  EXPECT_EQ(decode_sdo_reply(std_frame(0x585, {0x4B, 0x10, 0x60, 0, 10, 0, 0, 0}), 5, 0x6000, 0)
                .error()
                .code,
            DriverErrc::framing);
  EXPECT_EQ(decode_sdo_reply(std_frame(0x585, {0x4B, 0x00, 0x60}), 5, 0x6000, 0).error().code,
            DriverErrc::framing);
  EXPECT_EQ(decode_sdo_reply(std_frame(0x585, {0x41, 0x00, 0x60, 0, 10, 0, 0, 0}), 5, 0x6000, 0)
                .error()
                .code,
            DriverErrc::framing);
  EXPECT_EQ(decode_sdo_reply(std_frame(0x605, {0x4B, 0x00, 0x60, 0, 10, 0, 0, 0}), 5, 0x6000, 0)
                .error()
                .code,
            DriverErrc::framing);
}

TEST(Cia410, Tpdo1DecodesWithTheResolution) {
  using namespace canopen;
  // 0x04D2 = 1234, 0xFDC9 = -567: at 0x6000 = 10 (0.01 deg) X +12.34, Y -5.67.
  const auto f = std_frame(0x185, {0xD2, 0x04, 0xC9, 0xFD});
  auto s = decode_tpdo1(f, 5, 10);
  ASSERT_TRUE(s.has_value());
  EXPECT_DOUBLE_EQ(s->long_deg, 12.34);
  EXPECT_DOUBLE_EQ(s->lateral_deg, -5.67);
  EXPECT_DOUBLE_EQ(decode_tpdo1(f, 5, 1)->long_deg, 1.234);
  EXPECT_DOUBLE_EQ(decode_tpdo1(f, 5, 1000)->lateral_deg, -567.0);
  EXPECT_EQ(decode_tpdo1(std_frame(0x185, {0xD2, 0x04, 0xC9}), 5, 10).error().code,
            DriverErrc::framing);
  EXPECT_EQ(decode_tpdo1(f, 6, 10).error().code, DriverErrc::wrong_address);
  EXPECT_EQ(decode_tpdo1(std_frame(0x285, {0xD2, 0x04, 0xC9, 0xFD}), 5, 10).error().code,
            DriverErrc::framing);
  EXPECT_FALSE(decode_tpdo1(f, 5, 0).has_value());
  auto enc = encode_tpdo1(5, 10, {12.34, -5.67});
  ASSERT_TRUE(enc.has_value());
  EXPECT_EQ(*enc, f);
  EXPECT_EQ(encode_tpdo1(5, 1, {40.0, 0.0}).error().code, DriverErrc::out_of_range);
}

TEST(Cia410, HeartbeatAndEmergency) {
  using namespace canopen;
  EXPECT_EQ(*decode_heartbeat(std_frame(0x705, {0x05}), 5), NmtState::operational);
  EXPECT_EQ(*decode_heartbeat(std_frame(0x705, {0x7F}), 5), NmtState::pre_operational);
  EXPECT_EQ(*decode_heartbeat(std_frame(0x705, {0x00}), 5), NmtState::boot_up);
  EXPECT_EQ(*decode_heartbeat(std_frame(0x705, {0x84}), 5), NmtState::stopped);  // toggle bit
  EXPECT_FALSE(decode_heartbeat(std_frame(0x705, {0x33}), 5).has_value());
  EXPECT_FALSE(decode_heartbeat(std_frame(0x705, {}), 5).has_value());
  EXPECT_EQ(encode_heartbeat(5, NmtState::operational), std_frame(0x705, {0x05}));
  auto e = decode_emcy(std_frame(0x085, {0x00, 0x50, 0x81, 1, 2, 3, 4, 5}), 5);
  ASSERT_TRUE(e.has_value());
  EXPECT_EQ(e->code, 0x5000);
  EXPECT_EQ(e->error_register, 0x81);
  EXPECT_EQ(e->vendor[4], 5);
  EXPECT_EQ(encode_emcy(5, *e), std_frame(0x085, {0x00, 0x50, 0x81, 1, 2, 3, 4, 5}));
  EXPECT_FALSE(decode_emcy(std_frame(0x085, {0x00, 0x50}), 5).has_value());
  EXPECT_FALSE(decode_emcy(std_frame(0x080, {0, 0, 0, 0, 0, 0, 0, 0}), 0).has_value());
}

TEST(J1939, IdentifierLayout) {
  using namespace j1939;
  const auto id = parse_id(0x0CF01380);
  EXPECT_EQ(id.priority, 3);
  EXPECT_EQ(id.pgn, kPgnSsi);
  EXPECT_EQ(id.source, 0x80);
  EXPECT_EQ(id.destination, 0xFF);
  EXPECT_EQ(encode_id(id), 0x0CF01380u);
  const auto any = parse_id(0x18FF0203);  // docs/devices.md §5 example
  EXPECT_EQ(any.priority, 6);
  EXPECT_EQ(any.pgn, 0xFF02u);
  EXPECT_EQ(any.source, 0x03);
  const auto pdu1 = parse_id(0x18EA1020);  // PF 0xEA < 240: PS is the destination
  EXPECT_EQ(pdu1.pgn, 0xEA00u);
  EXPECT_EQ(pdu1.destination, 0x10);
  EXPECT_EQ(encode_id(pdu1), 0x18EA1020u);
}

TEST(J1939, SsiAndSsi2Decode) {
  using namespace j1939;
  // pitch 32500 * 0.002 - 64 = +1.0, roll 30750 * 0.002 - 64 = -2.5, rate 32000 -> 0, latency 4 ->
  // 2 ms.
  auto s =
      decode_ssi(ext_frame(0x0CF01380, {0xF4, 0x7E, 0x1E, 0x78, 0x00, 0x7D, 0x00, 0x04}), 0x80);
  ASSERT_TRUE(s.has_value());
  EXPECT_NEAR(s->pitch_deg, 1.0, 1e-12);
  EXPECT_NEAR(s->roll_deg, -2.5, 1e-12);
  EXPECT_NEAR(*s->pitch_rate_deg_per_s, 0.0, 1e-12);
  EXPECT_DOUBLE_EQ(s->latency_ms, 2.0);
  // 0x7D8000 / 32768 - 250 = +1.0, 0x7BC000 / 32768 - 250 = -2.5.
  auto s2 =
      decode_ssi2(ext_frame(0x0CF02980, {0x00, 0x80, 0x7D, 0x00, 0xC0, 0x7B, 0x00, 0x04}), 0x80);
  ASSERT_TRUE(s2.has_value());
  EXPECT_DOUBLE_EQ(s2->pitch_deg, 1.0);
  EXPECT_DOUBLE_EQ(s2->roll_deg, -2.5);
  EXPECT_FALSE(s2->pitch_rate_deg_per_s.has_value());
  // Source-address filter, other PGN, standard id, short frame, not available.
  EXPECT_EQ(
      decode_ssi(ext_frame(0x0CF01381, {0xF4, 0x7E, 0x1E, 0x78, 0, 0x7D, 0, 4}), 0x80).error().code,
      DriverErrc::wrong_address);
  EXPECT_EQ(
      decode_ssi(ext_frame(0x0CF02980, {0xF4, 0x7E, 0x1E, 0x78, 0, 0x7D, 0, 4}), 0x80).error().code,
      DriverErrc::framing);
  EXPECT_EQ(
      decode_ssi(std_frame(0x080, {0xF4, 0x7E, 0x1E, 0x78, 0, 0x7D, 0, 4}), 0x80).error().code,
      DriverErrc::framing);
  EXPECT_EQ(decode_ssi(ext_frame(0x0CF01380, {0xF4, 0x7E, 0x1E}), 0x80).error().code,
            DriverErrc::framing);
  EXPECT_EQ(
      decode_ssi(ext_frame(0x0CF01380, {0xFF, 0xFF, 0x1E, 0x78, 0, 0x7D, 0, 4}), 0x80).error().code,
      DriverErrc::out_of_range);
  EXPECT_EQ(
      decode_ssi2(ext_frame(0x0CF02980, {0, 0, 0xFE, 0, 0xC0, 0x7B, 0, 4}), 0x80).error().code,
      DriverErrc::out_of_range);
  // Any priority is accepted.
  EXPECT_TRUE(
      decode_ssi(ext_frame(0x18F01380, {0xF4, 0x7E, 0x1E, 0x78, 0, 0x7D, 0, 4}), 0x80).has_value());
  EXPECT_EQ(encode_ssi(0x80, *s),
            ext_frame(0x0CF01380, {0xF4, 0x7E, 0x1E, 0x78, 0x00, 0x7D, 0x00, 0x04}));
  EXPECT_EQ(encode_ssi2(0x80, *s2),
            ext_frame(0x0CF02980, {0x00, 0x80, 0x7D, 0x00, 0xC0, 0x7B, 0x00, 0x04}));
}

TEST(J1939, AveragerKeepsTheSpread) {
  j1939::Averager a;
  for (int k = 0; k < 10; ++k) a.add(k % 2 ? 0.99 : 1.01, -2.5);
  EXPECT_EQ(a.count(), 10u);
  EXPECT_NEAR(a.mean_x(), 1.0, 1e-12);
  EXPECT_NEAR(a.stddev_x(), 0.01 * std::sqrt(10.0 / 9.0), 1e-12);
  EXPECT_NEAR(a.stddev_y(), 0.0, 1e-12);
  a.reset();
  EXPECT_EQ(a.count(), 0u);
  EXPECT_EQ(a.stddev_x(), 0.0);
}

TEST(Candump, ParsesTheLogFormat) {
  using namespace candump;
  auto l = parse_line("(1436509052.249713) can0 18FF0203#0102030405060708");
  ASSERT_TRUE(l.has_value());
  EXPECT_EQ(l->utc_ns, 1436509052249713000);
  EXPECT_EQ(l->interface, "can0");
  EXPECT_TRUE(l->frame.extended);
  EXPECT_EQ(l->frame.id, 0x18FF0203u);
  EXPECT_EQ(bytes(l->frame), (V{1, 2, 3, 4, 5, 6, 7, 8}));
  EXPECT_EQ(format_line(*l), "(1436509052.249713) can0 18FF0203#0102030405060708");
  auto s = parse_line("(0.000001) vcan0 080#\r\n");
  ASSERT_TRUE(s.has_value());
  EXPECT_FALSE(s->frame.extended);
  EXPECT_EQ(s->frame.len, 0);
  EXPECT_EQ(format_line(*s), "(0.000001) vcan0 080#");
  auto r = parse_line("(1.000000) can0 123#R");
  ASSERT_TRUE(r.has_value());
  EXPECT_TRUE(r->frame.rtr);
  EXPECT_EQ(parse_line("(1.000000) can0 123#R4")->frame.len, 4);
  for (const char* bad :
       {"", "1.0 can0 123#00", "(1.0) can0 123#00", "(1.000000) can0", "(1.000000) can0 1234#00",
        "(1.000000) can0 800#00", "(1.000000) can0 12G#00", "(1.000000) can0 123#0",
        "(1.000000) can0 123#001122334455667788", "(1.000000) can0 123#00 extra",
        "(1.000000) can0 123##100", "(x.000000) can0 123#", "(1.000000) can0 123#ZZ",
        "(1.000000) can0 123#R9"})
    EXPECT_FALSE(parse_line(bad).has_value()) << bad;
}

TEST(Candump, CaptureHeaderAndLineNumbers) {
  auto c = candump::parse("# Device: x\n# Bus: CAN\n\n(1.000000) can0 123#00\n", "t.log");
  ASSERT_TRUE(c.has_value());
  ASSERT_EQ(c->header.size(), 2u);
  EXPECT_EQ(c->header[0].first, "Device");
  EXPECT_EQ(c->header[0].second, "x");
  EXPECT_EQ(c->frames.size(), 1u);
  auto bad = candump::parse("(1.000000) can0 123#00\nnonsense\n", "t.log");
  ASSERT_FALSE(bad.has_value());
  EXPECT_NE(bad.error().message.find("t.log:2"), std::string::npos) << bad.error().message;
}

}  // namespace
}  // namespace plumb::drivers
