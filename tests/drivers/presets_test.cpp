// SPDX-License-Identifier: Apache-2.0
// Driver selection by name: unknown names and options are errors listing the valid ones.
#include "plumb/drivers/presets.hpp"

#include <gtest/gtest.h>

namespace plumb::drivers {
namespace {

TEST(Registry, NamesAndFamilies) {
  const auto names = driver_names();
  const std::vector<std::string> want{"bewis-bwm826",   "bewis-lis344", "jingyan-tll90s",
                                      "modbus-generic", "rion-sca126t", "witmotion-wt901c-485"};
  EXPECT_EQ(names, want);
  EXPECT_EQ(*protocol_of("witmotion-wt901c-485"), "modbus-rtu");
  EXPECT_EQ(*protocol_of("rion-sca126t"), "bcd");
  auto bad = protocol_of("witmotion");
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().code, DriverErrc::invalid_config);
  EXPECT_NE(bad.error().message.find("jingyan-tll90s"), std::string::npos);
}

TEST(Registry, UnknownOptionListsValidKeys) {
  SensorOptions o{"s1", "modbus-generic", 3, {{"scael", "0.01"}}};
  auto r = resolve_modbus_sensor(o);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, DriverErrc::invalid_config);
  EXPECT_NE(r.error().message.find("scael"), std::string::npos);
  EXPECT_NE(r.error().message.find("word_order"), std::string::npos);
  SensorOptions b{"s2", "bewis-lis344", 0, {{"decimals", "2"}}};
  auto rb = resolve_bcd_sensor(b);
  ASSERT_FALSE(rb);
  EXPECT_NE(rb.error().message.find("layout"), std::string::npos);
}

TEST(Registry, GenericMapFromOptions) {
  SensorOptions o{"s1",
                  "modbus-generic",
                  7,
                  {{"function", "4"},
                   {"start_register", "0x10"},
                   {"x_offset", "0"},
                   {"y_offset", "2"},
                   {"type", "float32"},
                   {"word_order", "CDAB"},
                   {"scale", "1"},
                   {"temperature_register_offset", "4"},
                   {"temperature_type", "int16"},
                   {"temperature_scale", "0.1"}}};
  auto r = resolve_modbus_sensor(o);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->address, 7);
  EXPECT_EQ(r->map.function, 4);
  EXPECT_EQ(r->map.start_register, 0x10);
  EXPECT_EQ(r->map.y.type, modbus::ValueType::float32);
  EXPECT_EQ(r->map.x.order, modbus::WordOrder::cdab);
  ASSERT_TRUE(r->map.temperature);
  EXPECT_EQ(r->map.temperature->register_offset, 4);
  EXPECT_DOUBLE_EQ(r->map.temperature->scale, 0.1);
  const auto reads = modbus::plan_reads(r->map);
  ASSERT_EQ(reads.size(), 1u);
  EXPECT_EQ(reads[0].count, 5);
}

TEST(Registry, BadValues) {
  EXPECT_FALSE(resolve_modbus_sensor({"s", "modbus-generic", 0, {}}));    // address 0
  EXPECT_FALSE(resolve_modbus_sensor({"s", "modbus-generic", 248, {}}));  // address 248
  EXPECT_FALSE(resolve_modbus_sensor({"s", "modbus-generic", 1, {{"type", "int8"}}}));
  EXPECT_FALSE(resolve_modbus_sensor({"s", "modbus-generic", 1, {{"function", "6"}}}));
  EXPECT_FALSE(resolve_modbus_sensor({"s", "modbus-generic", 1, {{"scale", "abc"}}}));
  EXPECT_FALSE(resolve_bcd_sensor({"s", "bewis-lis344", 256, {}}));  // 1-byte address
  EXPECT_TRUE(resolve_bcd_sensor({"s", "bewis-bwm826", 256, {}}));   // 2-byte address
  EXPECT_FALSE(resolve_bcd_sensor({"s", "bewis-lis344", 1, {{"address_width", "3"}}}));
  auto wit = resolve_modbus_sensor({"s", "witmotion-wt901c-485", -1, {}});
  ASSERT_TRUE(wit);
  EXPECT_EQ(wit->address, 0x50);  // docs/devices.md: default slave 0x50
}

TEST(Registry, MakeBus) {
  BusOptions o;
  o.protocol = "can";
  o.serial.device = "/dev/null";
  auto r = make_bus(o);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("modbus-rtu"), std::string::npos);
  o.protocol = "modbus-rtu";
  o.serial.baud = 12345;
  EXPECT_FALSE(make_bus(o));
  o.serial.baud = 9600;
  o.serial.parity = 'X';
  EXPECT_FALSE(make_bus(o));
  o.serial.parity = 'E';
  auto ok = make_bus(o);
  ASSERT_TRUE(ok);
  EXPECT_EQ((*ok)->protocol(), "modbus-rtu");
  EXPECT_FALSE((*ok)->add_sensor({"x", "bewis-lis344", 0, {}}));  // wrong family
}

}  // namespace
}  // namespace plumb::drivers
