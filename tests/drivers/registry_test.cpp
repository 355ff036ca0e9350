// SPDX-License-Identifier: Apache-2.0
// The one protocol table (plumb/drivers/registry.hpp): both factories dispatch through it,
// each refuses the other transport's protocols, and errors list the valid names.
#include "plumb/drivers/registry.hpp"

#include <gtest/gtest.h>

#include <memory>
#include <vector>

#include "plumb/drivers/can_bus.hpp"
#include "plumb/drivers/presets.hpp"
#include "plumb/time.hpp"

namespace pd = plumb::drivers;

TEST(ProtocolTable, ListsEveryFamilyWithItsTransport) {
  ASSERT_EQ(pd::protocols().size(), 4u);
  EXPECT_EQ(pd::find_protocol(pd::kProtocolModbus)->transport, pd::Transport::serial);
  EXPECT_EQ(pd::find_protocol(pd::kProtocolBcd)->transport, pd::Transport::serial);
  EXPECT_EQ(pd::find_protocol(pd::kProtocolCanopen)->transport, pd::Transport::can);
  EXPECT_EQ(pd::find_protocol(pd::kProtocolJ1939)->transport, pd::Transport::can);
  EXPECT_EQ(pd::find_protocol("profibus"), nullptr);
  EXPECT_TRUE(pd::is_can_protocol("j1939"));
  EXPECT_FALSE(pd::is_can_protocol("bcd"));
  EXPECT_FALSE(pd::is_can_protocol("profibus"));
  EXPECT_EQ(pd::protocol_names(pd::Transport::serial), "modbus-rtu, bcd");
  EXPECT_EQ(pd::protocol_names(pd::Transport::can), "canopen, j1939");
}

TEST(ProtocolTable, SerialFactoryRefusesACanProtocolAndNamesTheValidOnes) {
  pd::BusOptions o;
  o.serial.device = "/dev/null";
  o.protocol = "canopen";
  auto bus = pd::make_bus(o);
  ASSERT_FALSE(bus);
  EXPECT_EQ(bus.error().code, pd::DriverErrc::invalid_config);
  EXPECT_NE(bus.error().message.find("'canopen'; valid: modbus-rtu, bcd"), std::string::npos)
      << bus.error().message;
  o.protocol = "bcd";
  EXPECT_TRUE(pd::make_bus(o));
}

TEST(ProtocolTable, CanFactoryRefusesASerialProtocolAndNamesTheValidOnes) {
  pd::CanBusOptions o;
  o.interface = "unix:/nonexistent";
  o.protocol = "modbus-rtu";
  auto bus = pd::make_can_bus(o);
  ASSERT_FALSE(bus);
  EXPECT_NE(bus.error().message.find("'modbus-rtu'; valid: canopen, j1939"), std::string::npos)
      << bus.error().message;
  for (auto proto : {pd::kProtocolCanopen, pd::kProtocolJ1939}) {
    o.protocol = std::string(proto);
    auto made = pd::make_can_bus(o);
    ASSERT_TRUE(made) << proto;
    EXPECT_EQ((*made)->protocol(), proto);
    EXPECT_FALSE((*made)->is_open());  // made closed: nothing opened yet
  }
}

// Every bus's poll() checks the index first (drivers/src/recovery.hpp, poll_sensor): a bad
// index is invalid_config naming it, and nothing is opened.
TEST(ProtocolTable, EveryBusRefusesAPollOfASensorItDoesNotHave) {
  std::vector<std::unique_ptr<pd::Bus>> buses;
  for (auto proto : {pd::kProtocolModbus, pd::kProtocolBcd}) {
    pd::BusOptions o;
    o.serial.device = "/nonexistent/tty";
    o.protocol = std::string(proto);
    buses.push_back(pd::make_bus(o).value());
  }
  for (auto proto : {pd::kProtocolCanopen, pd::kProtocolJ1939}) {
    pd::CanBusOptions o;
    o.interface = "unix:/nonexistent";
    o.protocol = std::string(proto);
    buses.push_back(pd::make_can_bus(o).value());
  }
  for (auto& bus : buses) {
    auto r = bus->poll(3, plumb::mono_now());
    ASSERT_FALSE(r) << bus->protocol();
    EXPECT_EQ(r.error().code, pd::DriverErrc::invalid_config) << bus->protocol();
    EXPECT_EQ(r.error().message, "no sensor 3") << bus->protocol();
    EXPECT_FALSE(bus->is_open()) << bus->protocol();
  }
}
