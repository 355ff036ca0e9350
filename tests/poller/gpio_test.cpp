// SPDX-License-Identifier: Apache-2.0
// GPIO seam: the recording fake, libgpiod (skipped without a chip), and the DE/RE direction hook.
#include "plumb/drivers/gpio.hpp"

#include <gtest/gtest.h>

#include "fake_bus.hpp"
#include "plumb/drivers/gpio_gpiod.hpp"
#include "rtu_responder.hpp"

namespace plumb::drivers {
namespace {

TEST(FakeOutputLine, RecordsEveryChangeWithItsTime) {
  FakeOutputLine line("de", false);
  const std::int64_t t0 = monotonic_ns();
  ASSERT_TRUE(line.set(true).has_value());
  ASSERT_TRUE(line.set(false).has_value());
  line.fail_next(1);
  EXPECT_FALSE(line.set(true).has_value());
  EXPECT_FALSE(line.get());
  const auto c = line.changes();
  ASSERT_EQ(c.size(), 2u);
  EXPECT_TRUE(c[0].active);
  EXPECT_FALSE(c[1].active);
  EXPECT_GE(c[0].mono_ns, t0);
  EXPECT_LE(c[0].mono_ns, c[1].mono_ns);
}

TEST(GpiodLine, MissingChipIsPortUnavailable) {
  GpioLineConfig c;
  c.chip = "plumb-no-such-chip";
  auto l = open_gpio_line(c);
  ASSERT_FALSE(l.has_value());
  EXPECT_EQ(l.error().code, DriverErrc::port_unavailable);
  EXPECT_NE(l.error().message.find("plumb-no-such-chip"), std::string::npos);
}

TEST(GpiodLine, RealChipToggles) {
  const char* chip = std::getenv("PLUMB_TEST_GPIO_CHIP");  // e.g. a gpio-sim bank
  if (!gpio_chip_present() || chip == nullptr)
    GTEST_SKIP() << "no /dev/gpiochip* (no gpio-sim or gpio-mockup here) or "
                    "PLUMB_TEST_GPIO_CHIP unset: the libgpiod line is not exercised";
  GpioLineConfig c;
  c.chip = chip;
  c.offset = 0;
  auto l = open_gpio_line(c);
  ASSERT_TRUE(l.has_value()) << l.error().message;
  EXPECT_TRUE((*l)->set(true).has_value());
  EXPECT_TRUE((*l)->get());
  EXPECT_TRUE((*l)->set(false).has_value());
}

// A modbus-rtu bus on the pty at 115200 baud, plain termios (no RS-485 mode, no lock),
// answering within 300 ms.
BusOptions pty_bus_options(const std::string& device) {
  BusOptions o;
  o.protocol = "modbus-rtu";
  o.serial.device = device;
  o.serial.baud = 115200;
  o.rs485_mode = false;
  o.lock = false;
  o.response_timeout_ms = 300;
  return o;
}

// The one DE/RE mechanism: a line bound into BusOptions::direction, which the Modbus bus
// installs as libmodbus's custom RTS. DE is raised before the request goes out and dropped
// before the reply can arrive.
TEST(DirectionHook, DeLineFramesEachModbusRequest) {
  auto pty = poller::test::open_pty();
  poller::test::Responder responder(pty.master.get());
  FakeOutputLine de("de-re", false);
  BusOptions o = pty_bus_options(pty.slave_path);
  o.direction = direction_hook(de);
  auto bus = make_bus(o);
  ASSERT_TRUE(bus.has_value()) << bus.error().message;
  ASSERT_TRUE((*bus)->add_sensor({"w", "witmotion-wt901c-485", poller::test::kGood, {}}));
  std::size_t before = 0;
  for (int k = 0; k < 3; ++k) {
    const std::int64_t t_call = monotonic_ns();
    auto r = (*bus)->poll(0, mono_time(t_call) + std::chrono::seconds(1));
    const std::int64_t t_done = monotonic_ns();
    ASSERT_TRUE(r.has_value()) << r.error().message;
    const auto c = de.changes();
    // Opening chooses the RTS mode, which drops the line once (receive) before the first
    // request; each request is then one true/false pair inside the call.
    if (k == 0) {
      ASSERT_FALSE(c.empty());
      EXPECT_FALSE(c.front().active);
      before = 1;
    }
    ASSERT_EQ(c.size(), before + 2) << k;
    EXPECT_TRUE(c[before].active);
    EXPECT_FALSE(c[before + 1].active);
    EXPECT_GE(c[before].mono_ns, t_call);
    EXPECT_LE(c[before + 1].mono_ns, t_done);
    // libmodbus holds DE for rts_delay + 8 bytes * onebyte_time; at 115200 8N1 one byte is
    // 10 bits = 86.8 us (MB over Serial Line §2.5.1), so at least 8 * 86.8 us.
    EXPECT_GE(c[before + 1].mono_ns - c[before].mono_ns, 8 * 86'800);
    before = c.size();
  }
  // Closed, the bus leaves the line alone.
  (*bus)->close();
  EXPECT_FALSE(de.get());
  EXPECT_EQ(de.changes().size(), before);
}

// A failing line cannot fail the transaction through the hook: it is counted (and logged
// once), and the reading still arrives.
TEST(DirectionHook, FailingLineIsCountedNotFatal) {
  auto pty = poller::test::open_pty();
  poller::test::Responder responder(pty.master.get());
  FakeOutputLine de("de-re", false);
  auto failures = std::make_shared<std::atomic<long>>(0);
  BusOptions o = pty_bus_options(pty.slave_path);
  o.direction = direction_hook(de, failures);
  auto bus = make_bus(o);
  ASSERT_TRUE(bus.has_value()) << bus.error().message;
  ASSERT_TRUE((*bus)->add_sensor({"w", "witmotion-wt901c-485", poller::test::kGood, {}}));
  ASSERT_TRUE((*bus)->poll(0, mono_now() + std::chrono::seconds(1)).has_value());
  de.fail_next(2);
  auto r = (*bus)->poll(0, mono_now() + std::chrono::seconds(1));
  EXPECT_EQ(failures->load(), 2);
  // On a pty the level does not matter: the request still goes out and is answered.
  EXPECT_TRUE(r.has_value()) << r.error().message;
}

}  // namespace
}  // namespace plumb::drivers
