// SPDX-License-Identifier: Apache-2.0
// Tests of baud_constant (serial_port.hpp): each standard rate maps to its termios(3) constant,
// and any other rate is invalid_config with the list of the valid ones.
#include <gtest/gtest.h>
#include <termios.h>

#include "plumb/drivers/serial_port.hpp"

namespace {

using plumb::drivers::baud_constant;
using plumb::drivers::DriverErrc;

TEST(BaudConstant, EveryStandardRate) {
  const std::pair<int, unsigned> rates[] = {{1200, B1200},   {2400, B2400},     {4800, B4800},
                                            {9600, B9600},   {19200, B19200},   {38400, B38400},
                                            {57600, B57600}, {115200, B115200}, {230400, B230400}};
  for (const auto& [baud, constant] : rates) {
    const auto b = baud_constant(baud);
    ASSERT_TRUE(b) << baud;
    EXPECT_EQ(*b, constant) << baud;
  }
}

TEST(BaudConstant, OtherRatesNameTheValidOnes) {
  for (int baud : {0, -9600, 300, 14400, 460800}) {
    const auto b = baud_constant(baud);
    ASSERT_FALSE(b) << baud;
    EXPECT_EQ(b.error().code, DriverErrc::invalid_config);
    EXPECT_EQ(b.error().message, "baud " + std::to_string(baud) +
                                     " is not one of 1200, 2400, 4800, 9600, 19200, 38400, "
                                     "57600, 115200, 230400");
  }
}

}  // namespace
