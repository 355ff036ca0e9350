// SPDX-License-Identifier: Apache-2.0
// Modbus RTU codec tests: the literal frames of docs/devices.md §1 and every bad case.
#include "plumb/drivers/modbus_codec.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "plumb/drivers/presets.hpp"

namespace plumb::drivers {
namespace {

using Bytes = std::vector<std::uint8_t>;

TEST(ModbusCrc, LiteralFramesOfDevicesMd) {
  // docs/devices.md §1: every frame ends with its CRC, low byte first.
  const std::vector<Bytes> frames{
      {0x50, 0x03, 0x00, 0x3D, 0x00, 0x02, 0x58, 0x46},  // WitMotion read roll+pitch
      {0x50, 0x03, 0x00, 0x3D, 0x00, 0x03, 0x99, 0x86},  // WitMotion roll+pitch+yaw
      {0x50, 0x06, 0x00, 0x69, 0xB5, 0x88, 0x22, 0xA1},  // WitMotion unlock
      {0x50, 0x06, 0x00, 0x00, 0x00, 0x00, 0x84, 0x4B},  // WitMotion save
      {0x01, 0x03, 0x00, 0x66, 0x00, 0x04, 0xA4, 0x16},  // JingYan read X,Y
  };
  for (const auto& f : frames) {
    const std::uint16_t crc = modbus::crc16(std::span(f).first(6));
    EXPECT_EQ(crc & 0xFF, f[6]);
    EXPECT_EQ(crc >> 8, f[7]);
  }
}

TEST(ModbusRequest, EncodesTheLiteralReadRequests) {
  EXPECT_EQ(modbus::encode_read_request(0x50, 0x03, 0x3D, 2),
            (Bytes{0x50, 0x03, 0x00, 0x3D, 0x00, 0x02, 0x58, 0x46}));
  EXPECT_EQ(modbus::encode_read_request(0x01, 0x03, 0x66, 4),
            (Bytes{0x01, 0x03, 0x00, 0x66, 0x00, 0x04, 0xA4, 0x16}));
}

TEST(ModbusRequest, DecodesAndRejects) {
  const Bytes ok{0x01, 0x03, 0x00, 0x66, 0x00, 0x04, 0xA4, 0x16};
  auto r = modbus::decode_read_request(ok);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->address, 1);
  EXPECT_EQ(r->start, 0x66);
  EXPECT_EQ(r->count, 4);
  Bytes bad = ok;
  bad[7] ^= 1;
  EXPECT_EQ(modbus::decode_read_request(bad).error().code, DriverErrc::checksum);
  EXPECT_EQ(modbus::decode_read_request(std::span(ok).first(7)).error().code, DriverErrc::framing);
}

TEST(ModbusPlan, PresetsNeedOneRequest) {
  for (const auto& p : modbus_presets()) {
    const auto reads = modbus::plan_reads(p.map);
    EXPECT_EQ(reads.size(), 1u) << p.name;
  }
  // WitMotion: 0x3D..0x40 in one read (roll, pitch, yaw, temperature).
  const auto wit = modbus::plan_reads(modbus_presets()[2].map);
  EXPECT_EQ(wit[0].start, 0x3D);
  EXPECT_EQ(wit[0].count, 4);
  // JingYan: exactly the request of docs/devices.md, 0x66 count 4.
  const auto jy = modbus::plan_reads(modbus_presets()[0].map);
  EXPECT_EQ(jy[0].start, 0x66);
  EXPECT_EQ(jy[0].count, 4);
}

TEST(ModbusPlan, FarTemperatureTakesTwoReads) {
  modbus::RegisterMap m;
  m.start_register = 0;
  m.x = {0, modbus::ValueType::int16, modbus::WordOrder::abcd, 1, 0};
  m.y = {1, modbus::ValueType::int16, modbus::WordOrder::abcd, 1, 0};
  m.temperature = modbus::ValueField{500, modbus::ValueType::int16, modbus::WordOrder::abcd, 1, 0};
  const auto reads = modbus::plan_reads(m);
  ASSERT_EQ(reads.size(), 2u);
  EXPECT_EQ(reads[1].start, 500);
}

TEST(ModbusResponse, WitMotionRegistersDecodeToDegrees) {
  const auto& map = modbus_presets()[2].map;  // witmotion-wt901c-485
  ASSERT_EQ(modbus_presets()[2].name, "witmotion-wt901c-485");
  // roll 0x0100 = 256/32768*180 = 1.40625 deg; pitch 0xFF00 = -1.40625; temp 2534 = 25.34 C.
  const std::vector<std::uint16_t> regs{0x0100, 0xFF00, 0x1234, 2534};
  const auto frame = modbus::encode_read_response(0x50, 0x03, regs);
  ASSERT_EQ(frame.size(), 5u + 8u);
  auto decoded = modbus::decode_read_response(frame, 0x50, 0x03, 4);
  ASSERT_TRUE(decoded);
  auto axes = modbus::decode_axes(map, 0x3D, *decoded);
  ASSERT_TRUE(axes);
  EXPECT_DOUBLE_EQ(axes->x_deg, 1.40625);
  EXPECT_DOUBLE_EQ(axes->y_deg, -1.40625);
  ASSERT_TRUE(axes->temperature_c);
  EXPECT_NEAR(*axes->temperature_c, 25.34, 1e-12);
}

TEST(ModbusResponse, JingYanInt32HighWordFirst) {
  const auto& map = modbus_presets()[0].map;
  // X = -12345 counts = -12.345 deg (0xFFFFCFC7), Y = 70000 counts = 70.000 deg (0x00011170).
  const std::vector<std::uint16_t> regs{0xFFFF, 0xCFC7, 0x0001, 0x1170};
  auto axes = modbus::decode_axes(map, 0x66, regs);
  ASSERT_TRUE(axes);
  EXPECT_NEAR(axes->x_deg, -12.345, 1e-12);
  EXPECT_NEAR(axes->y_deg, 70.0, 1e-12);
  EXPECT_FALSE(axes->temperature_c);
}

TEST(ModbusResponse, BadCases) {
  const std::vector<std::uint16_t> regs{1, 2};
  const auto good = modbus::encode_read_response(0x50, 0x03, regs);
  ASSERT_TRUE(modbus::decode_read_response(good, 0x50, 0x03, 2));
  // short
  EXPECT_EQ(
      modbus::decode_read_response(std::span(good).first(good.size() - 1), 0x50, 3, 2).error().code,
      DriverErrc::framing);
  EXPECT_EQ(modbus::decode_read_response(std::span(good).first(3), 0x50, 3, 2).error().code,
            DriverErrc::framing);
  // long
  Bytes longer = good;
  longer.push_back(0);
  EXPECT_EQ(modbus::decode_read_response(longer, 0x50, 3, 2).error().code, DriverErrc::framing);
  // bad CRC
  Bytes bad = good;
  bad[3] ^= 0x01;
  EXPECT_EQ(modbus::decode_read_response(bad, 0x50, 3, 2).error().code, DriverErrc::checksum);
  // wrong address (valid CRC)
  const auto other = modbus::encode_read_response(0x51, 0x03, regs);
  EXPECT_EQ(modbus::decode_read_response(other, 0x50, 3, 2).error().code,
            DriverErrc::wrong_address);
  // wrong function
  const auto fn4 = modbus::encode_read_response(0x50, 0x04, regs);
  EXPECT_EQ(modbus::decode_read_response(fn4, 0x50, 3, 2).error().code, DriverErrc::framing);
}

TEST(ModbusResponse, ExceptionResponses) {
  // MB App Protocol §7: 1 illegal function, 2 illegal data address, 3 illegal data value,
  // 4 server device failure.
  for (std::uint8_t code : {1, 2, 3, 4, 6}) {
    const auto frame = modbus::encode_exception(0x50, 0x03, code);
    ASSERT_EQ(frame.size(), 5u);
    EXPECT_EQ(frame[1], 0x83);
    auto r = modbus::decode_read_response(frame, 0x50, 0x03, 2);
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().code, DriverErrc::modbus_exception);
    EXPECT_EQ(r.error().modbus_exception, code);
  }
  auto bad = modbus::encode_exception(0x50, 0x03, 2);
  bad[4] ^= 0xFF;
  EXPECT_EQ(modbus::decode_read_response(bad, 0x50, 3, 2).error().code, DriverErrc::checksum);
}

struct OrderCase {
  modbus::ValueType type;
  modbus::WordOrder order;
  std::vector<std::uint16_t> regs;
  double value;
};

TEST(ModbusField, AllTypesAndOrders) {
  using VT = modbus::ValueType;
  using WO = modbus::WordOrder;
  // 0x12345678 as A=12 B=34 C=56 D=78.
  const std::vector<OrderCase> cases{
      {VT::uint32, WO::abcd, {0x1234, 0x5678}, 305419896.0},
      {VT::uint32, WO::cdab, {0x5678, 0x1234}, 305419896.0},
      {VT::uint32, WO::badc, {0x3412, 0x7856}, 305419896.0},
      {VT::uint32, WO::dcba, {0x7856, 0x3412}, 305419896.0},
      {VT::int32, WO::abcd, {0xFFFF, 0xFFFE}, -2.0},
      {VT::int32, WO::cdab, {0xFFFE, 0xFFFF}, -2.0},
      {VT::int16, WO::abcd, {0xFFFE}, -2.0},
      {VT::int16, WO::badc, {0xFEFF}, -2.0},
      {VT::uint16, WO::abcd, {0x1234}, 4660.0},
      {VT::uint16, WO::dcba, {0x3412}, 4660.0},
      // 1.5f = 0x3FC00000
      {VT::float32, WO::abcd, {0x3FC0, 0x0000}, 1.5},
      {VT::float32, WO::cdab, {0x0000, 0x3FC0}, 1.5},
      {VT::float32, WO::badc, {0xC03F, 0x0000}, 1.5},
      {VT::float32, WO::dcba, {0x0000, 0xC03F}, 1.5},
  };
  for (const auto& c : cases) {
    const modbus::ValueField f{0, c.type, c.order, 1.0, 0.0};
    auto v = modbus::decode_field(f, c.regs);
    ASSERT_TRUE(v);
    EXPECT_DOUBLE_EQ(*v, c.value) << modbus::to_string(c.type) << " " << modbus::to_string(c.order);
    EXPECT_EQ(modbus::encode_field(f, c.value), c.regs)
        << modbus::to_string(c.type) << " " << modbus::to_string(c.order);
  }
}

TEST(ModbusField, ScaleOffsetAndRange) {
  modbus::RegisterMap m;
  m.x = {0, modbus::ValueType::uint16, modbus::WordOrder::abcd, 0.01, -180.0};
  m.y = {1, modbus::ValueType::uint16, modbus::WordOrder::abcd, 0.01, -180.0};
  m.min_deg = -30;
  m.max_deg = 30;
  auto ok = modbus::decode_axes(m, 0, std::vector<std::uint16_t>{18000 + 150, 18000 - 2999});
  ASSERT_TRUE(ok);
  EXPECT_NEAR(ok->x_deg, 1.5, 1e-9);
  EXPECT_NEAR(ok->y_deg, -29.99, 1e-9);
  auto out = modbus::decode_axes(m, 0, std::vector<std::uint16_t>{18000 + 3001, 18000});
  EXPECT_EQ(out.error().code, DriverErrc::out_of_range);
  // A NaN float is out of range, not a reading.
  modbus::RegisterMap f;
  f.x = {0, modbus::ValueType::float32, modbus::WordOrder::abcd, 1, 0};
  f.y = {2, modbus::ValueType::float32, modbus::WordOrder::abcd, 1, 0};
  auto nan = modbus::decode_axes(f, 0, std::vector<std::uint16_t>{0x7FC0, 0, 0, 0});
  EXPECT_EQ(nan.error().code, DriverErrc::out_of_range);
  // Too few registers: framing.
  EXPECT_EQ(modbus::decode_axes(f, 0, std::vector<std::uint16_t>{0, 0}).error().code,
            DriverErrc::framing);
}

}  // namespace
}  // namespace plumb::drivers
