// SPDX-License-Identifier: Apache-2.0
// Bewis / RION BCD codec tests: the checked frames of docs/devices.md §2 and every bad case.
#include "plumb/drivers/bcd_codec.hpp"

#include <gtest/gtest.h>

#include <vector>

#include "plumb/drivers/presets.hpp"

namespace plumb::drivers {
namespace {

using Bytes = std::vector<std::uint8_t>;

const BcdPreset& preset(std::string_view name) {
  for (const auto& p : bcd_presets())
    if (p.name == name) return p;
  ADD_FAILURE() << name;
  return bcd_presets()[0];
}

// `frame` with byte `at` set to `value` and its checksum recomputed, so that only that byte
// is wrong.
Bytes resealed(Bytes frame, std::size_t at, std::uint8_t value) {
  frame[at] = value;
  frame.back() = bcd::checksum(std::span(frame).subspan(1, frame.size() - 2));
  return frame;
}

bcd::ReplyLayout layout_of(std::string_view name) {
  return *bcd::parse_layout(preset(name).layout);
}

TEST(BcdRequest, LiteralReadRequests) {
  // docs/devices.md §2 table.
  EXPECT_EQ(bcd::build_read_xy({0x77, 1, bcd::AddressOrder::big_endian}, 0),
            (Bytes{0x77, 0x04, 0x00, 0x04, 0x08}));
  EXPECT_EQ(bcd::build_read_xy({0x77, 2, bcd::AddressOrder::big_endian}, 0),
            (Bytes{0x77, 0x05, 0x00, 0x00, 0x04, 0x09}));
  EXPECT_EQ(bcd::build_read_xy({0x77, 4, bcd::AddressOrder::big_endian}, 1),
            (Bytes{0x77, 0x07, 0x00, 0x00, 0x00, 0x01, 0x04, 0x0C}));
  EXPECT_EQ(bcd::build_read_xy({0x68, 1, bcd::AddressOrder::big_endian}, 0),
            (Bytes{0x68, 0x04, 0x00, 0x04, 0x08}));
  for (const auto& p : bcd_presets()) {
    const auto req = bcd::build_read_xy(p.framing, static_cast<std::uint32_t>(p.default_address));
    EXPECT_EQ(req[0], p.framing.header) << p.name;
  }
}

TEST(BcdReply, BewisLis344CheckedFrame) {
  const Bytes f{0x77, 0x0D, 0x00, 0x84, 0x10, 0x26, 0x80, 0x00, 0x33, 0x65, 0x00, 0x00, 0x00, 0xDF};
  const auto& p = preset("bewis-lis344");
  auto v = bcd::decode_read_xy_reply(p.framing, layout_of("bewis-lis344"), 0, f);
  ASSERT_TRUE(v) << v.error().message;
  EXPECT_DOUBLE_EQ(v->x_deg, -26.80);
  EXPECT_DOUBLE_EQ(v->y_deg, 33.65);
  EXPECT_FALSE(v->temperature_c);
}

TEST(BcdReply, BewisBwm826CheckedFrame) {
  const Bytes f{0x77, 0x11, 0x00, 0x00, 0x84, 0x00, 0x02, 0x01, 0x30,
                0x10, 0x00, 0x51, 0x20, 0x00, 0x00, 0x00, 0x00, 0x49};
  const auto& p = preset("bewis-bwm826");
  auto v = bcd::decode_read_xy_reply(p.framing, layout_of("bewis-bwm826"), 0, f);
  ASSERT_TRUE(v) << v.error().message;
  EXPECT_DOUBLE_EQ(v->x_deg, 2.0130);
  EXPECT_DOUBLE_EQ(v->y_deg, -0.5120);
}

TEST(BcdReply, RionSca126tCheckedFrame) {
  const Bytes f{0x68, 0x0D, 0x00, 0x84, 0x10, 0x02, 0x87, 0x10, 0x00, 0x85, 0x01, 0x59, 0x22, 0x3B};
  const auto& p = preset("rion-sca126t");
  auto v = bcd::decode_read_xy_reply(p.framing, layout_of("rion-sca126t"), 0, f);
  ASSERT_TRUE(v) << v.error().message;
  EXPECT_DOUBLE_EQ(v->x_deg, -2.87);
  EXPECT_DOUBLE_EQ(v->y_deg, -0.85);
  ASSERT_TRUE(v->temperature_c);
  EXPECT_DOUBLE_EQ(*v->temperature_c, 15.922);
}

TEST(BcdReply, BadCases) {
  const Bytes good{0x68, 0x0D, 0x00, 0x84, 0x10, 0x02, 0x87,
                   0x10, 0x00, 0x85, 0x01, 0x59, 0x22, 0x3B};
  const auto& p = preset("rion-sca126t");
  const auto layout = layout_of("rion-sca126t");
  auto code = [&](const Bytes& b, std::uint32_t addr = 0) {
    auto r = bcd::decode_read_xy_reply(p.framing, layout, addr, b);
    EXPECT_FALSE(r);
    return r ? DriverErrc::io_error : r.error().code;
  };
  EXPECT_EQ(code(Bytes(good.begin(), good.end() - 1)), DriverErrc::framing);  // short
  Bytes longer = good;
  longer.push_back(0x00);
  EXPECT_EQ(code(longer), DriverErrc::framing);  // long
  Bytes bad_cs = good;
  bad_cs.back() ^= 0x01;
  EXPECT_EQ(code(bad_cs), DriverErrc::checksum);
  EXPECT_EQ(code(good, 5), DriverErrc::wrong_address);
  Bytes hdr = good;
  hdr[0] = 0x77;  // a Bewis header on a RION bus
  EXPECT_EQ(code(hdr), DriverErrc::framing);
  // BCD digit > 9, with a recomputed checksum so only the digit is wrong.
  EXPECT_EQ(code(resealed(good, 5, 0x0A)), DriverErrc::framing);
  // Sign nibble 2: framing.
  EXPECT_EQ(code(resealed(good, 4, 0x20)), DriverErrc::framing);
  // Reply command that is not 0x84.
  EXPECT_EQ(code(resealed(good, 3, 0x81)), DriverErrc::framing);
  // LEN that does not match the frame.
  Bytes len = good;
  len[1] = 0x0C;
  EXPECT_EQ(code(len), DriverErrc::framing);
}

TEST(Bcd, EncodeRoundTripsAndRejectsOverflow) {
  EXPECT_EQ(*bcd::encode_bcd(-26.80, 3, 2), (Bytes{0x10, 0x26, 0x80}));
  EXPECT_EQ(*bcd::encode_bcd(20.10, 3, 2), (Bytes{0x00, 0x20, 0x10}));
  EXPECT_EQ(*bcd::encode_bcd(2.0130, 4, 4), (Bytes{0x00, 0x02, 0x01, 0x30}));
  EXPECT_EQ(*bcd::encode_bcd(15.922, 3, 3), (Bytes{0x01, 0x59, 0x22}));
  EXPECT_EQ(*bcd::encode_bcd(-0.001, 3, 2), (Bytes{0x00, 0x00, 0x00}));  // rounds to +0.00
  EXPECT_EQ(bcd::encode_bcd(1000.0, 3, 2).error().code, DriverErrc::out_of_range);
  EXPECT_DOUBLE_EQ(*bcd::decode_bcd(Bytes{0x00, 0x20, 0x10}, 2), 20.10);
}

TEST(Bcd, CommandsAreBuiltButAreOnlyFrames) {
  const bcd::Framing bewis{0x77, 1, bcd::AddressOrder::big_endian};
  // 0x05 + 00|01 set zero; LEN = 5, CS = 05 + 00 + 05 + 00 = 0x0A.
  EXPECT_EQ(bcd::build_set_zero(bewis, 0, false), (Bytes{0x77, 0x05, 0x00, 0x05, 0x00, 0x0A}));
  EXPECT_EQ(bcd::build_set_zero(bewis, 0, true), (Bytes{0x77, 0x05, 0x00, 0x05, 0x01, 0x0B}));
  EXPECT_EQ(bcd::build_set_address(bewis, 0, 0x02), (Bytes{0x77, 0x05, 0x00, 0x0F, 0x02, 0x16}));
  EXPECT_EQ(bcd::build_set_baud(bewis, 0, 0x04), (Bytes{0x77, 0x05, 0x00, 0x0B, 0x04, 0x14}));
  auto f = bcd::decode_frame(bewis, bcd::build_set_zero(bewis, 0, true));
  ASSERT_TRUE(f);
  EXPECT_EQ(f->command, bcd::kCmdSetZero);
}

TEST(Bcd, AddressWidthsAndOrder) {
  const bcd::Framing be{0x77, 4, bcd::AddressOrder::big_endian};
  const bcd::Framing le{0x77, 2, bcd::AddressOrder::little_endian};
  auto a = bcd::decode_frame(be, bcd::build_read_xy(be, 0x01020304));
  ASSERT_TRUE(a);
  EXPECT_EQ(a->address, 0x01020304u);
  const auto req = bcd::build_read_xy(le, 0x0102);
  EXPECT_EQ(req[2], 0x02);
  EXPECT_EQ(req[3], 0x01);
}

TEST(Bcd, Layouts) {
  auto l = bcd::parse_layout("x:3:2,y:3:2,t:3:3,skip:3");
  ASSERT_TRUE(l);
  EXPECT_EQ(bcd::layout_bytes(*l), 12u);
  EXPECT_EQ(bcd::format_layout(*l), "x:3:2,y:3:2,t:3:3,skip:3");
  EXPECT_FALSE(bcd::parse_layout("x:3"));
  EXPECT_FALSE(bcd::parse_layout("q:3:2"));
  EXPECT_FALSE(bcd::parse_layout("x:3:9"));
  EXPECT_FALSE(bcd::parse_layout(""));
}

}  // namespace
}  // namespace plumb::drivers
