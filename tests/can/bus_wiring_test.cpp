// SPDX-License-Identifier: Apache-2.0
// plumbd's bus wiring (daemon/bus_factory.hpp, Runtime::start_pollers): the CAN and GPIO keys
// of the configuration, GPIO lines opened through an injected opener and bound into the
// RS-485 direction hook and the poller's power switch, and the errors that name chip and bus.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <map>
#include <mutex>
#include <thread>

#include "plumb/daemon/bus_factory.hpp"
#include "plumb/daemon/runtime.hpp"
#include "plumb/drivers/gpio.hpp"
#include "plumb/sim/sim_bus.hpp"
#include "plumb/time.hpp"
#include "process_util.hpp"
#include "wait.hpp"

namespace plumb::daemon {
namespace {

using namespace std::chrono_literals;
using plumb::testing::TempDir;

const std::string kHead = R"([tower]
id = "t"
x_azimuth_deg = 0.0
height_m = 30.0
[[level]]
name = "L1"
height_m = 10.0
)";

std::string errors_of(const std::string& text) {
  auto r = config::parse(text, "t.toml");
  return r ? "<no error>" : r.error().message();
}

const std::string kCanBus = R"([[bus]]
name = "c0"
protocol = "canopen"
interface = "unix:/run/plumbsim/c0"
response_timeout_ms = 150
tpdo_trigger = "event_timer"
event_timer_ms = 250
sdo_timeout_ms = 40
heartbeat_timeout_ms = 700
)";

std::string can_sensor(const std::string& driver, int address) {
  return "[[sensor]]\nid = \"s\"\nbus = \"c0\"\nlevel = \"L1\"\ndriver = \"" + driver +
         "\"\naddress = " + std::to_string(address) + "\n";
}

TEST(BusConfig, CanBusKeysReachTheCanBusOptions) {
  auto r = config::parse(kHead + kCanBus + can_sensor("cia410", 5), "t.toml");
  ASSERT_TRUE(r) << r.error().message();
  const auto& b = r->buses.at(0);
  EXPECT_EQ(b.can.protocol, "canopen");
  EXPECT_EQ(b.can.interface, "unix:/run/plumbsim/c0");
  EXPECT_EQ(b.can.trigger, drivers::TpdoTrigger::event_timer);
  EXPECT_EQ(b.can.event_timer_ms, 250);
  EXPECT_EQ(b.can.sdo_timeout_ms, 40);
  EXPECT_EQ(b.can.heartbeat_timeout_ms, 700);
  EXPECT_EQ(r->sensors.at(0).resolved_address, 5);
  // A poll may need the node's SDO set-up (three exchanges) before its TPDO1.
  EXPECT_EQ(transaction_deadline_ms(*r, b), 150 + 3 * 40);
}

TEST(BusConfig, CanErrorsNameFileLineAndKey) {
  std::string e = errors_of(kHead + kCanBus + can_sensor("cia410", 0));
  EXPECT_NE(e.find("t.toml:22: key 'sensor[0].address'"), std::string::npos) << e;
  EXPECT_NE(e.find("not in 1..127"), std::string::npos) << e;
  e = errors_of(kHead + kCanBus + can_sensor("j1939-ssi", 0x80));
  EXPECT_NE(e.find("driver 'j1939-ssi' speaks j1939, but bus 'c0' is canopen"), std::string::npos)
      << e;
  e = errors_of(kHead + kCanBus + can_sensor("jingyan-tll90s", 1));
  EXPECT_NE(e.find("speaks modbus-rtu, but bus 'c0' is canopen"), std::string::npos) << e;
  e = errors_of(kHead + kCanBus + can_sensor("acme", 1));
  EXPECT_NE(e.find("CAN: cia410, j1939-ssi, j1939-ssi2"), std::string::npos) << e;
  std::string text = kHead + kCanBus + can_sensor("cia410", 5);
  text.replace(text.find("event_timer_ms = 250"), 20, "event_timer_ms = 70000");
  e = errors_of(text);
  EXPECT_NE(e.find("key 'bus[0].event_timer_ms': expected an integer in [1, 65535]"),
            std::string::npos)
      << e;
  e = errors_of(kHead + kCanBus + "[bus.gpio]\nchip = \"gpiochip0\"\nde_re_line = 3\n" +
                can_sensor("cia410", 5));
  EXPECT_NE(e.find("key 'bus[0].gpio.de_re_line': a CAN bus has no RS-485 direction line"),
            std::string::npos)
      << e;
}

std::string serial_bus(const std::string& device, const std::string& gpio) {
  return R"([[bus]]
name = "bus0"
protocol = "modbus-rtu"
device = ")" +
         device + R"("
baud = 115200
response_timeout_ms = 60
byte_timeout_ms = 20
turnaround_ms = 1
rs485_mode = false
)" + gpio;
}

TEST(BusConfig, PowerCycleKeysAreValidatedAndNeedAPowerLine) {
  const std::string gpio = R"([bus.gpio]
chip = "gpiochip0"
power_line = 27
power_active_low = true
power_cycle_after = 3
power_off_ms = 1500
power_settle_ms = 800
power_min_interval_ms = 60000
)";
  const std::string sensor =
      "[[sensor]]\nid = \"w\"\nbus = \"bus0\"\nlevel = \"L1\"\ndriver = \"jingyan-tll90s\"\n";
  auto r = config::parse(kHead + serial_bus("/dev/ttyS1", gpio) + sensor, "t.toml");
  ASSERT_TRUE(r) << r.error().message();
  const auto& g = r->buses.at(0).gpio;
  EXPECT_EQ(g.power_line, 27u);
  EXPECT_TRUE(g.power_active_low);
  EXPECT_EQ(g.power_cycle_after, 3);
  EXPECT_EQ(g.power_off_ms, 1500);
  EXPECT_EQ(g.power_settle_ms, 800);
  EXPECT_EQ(g.power_min_interval_ms, 60000);
  std::string e = errors_of(kHead +
                            serial_bus("/dev/ttyS1",
                                       "[bus.gpio]\nchip = \"gpiochip0\"\n"
                                       "de_re_line = 4\npower_off_ms = 100\n") +
                            sensor);
  EXPECT_NE(e.find("key 'bus[0].gpio.power_off_ms': needs power_line on this bus"),
            std::string::npos)
      << e;
  std::string bad = gpio;
  bad.replace(bad.find("power_cycle_after = 3"), 21, "power_cycle_after = 0");
  e = errors_of(kHead + serial_bus("/dev/ttyS1", bad) + sensor);
  EXPECT_NE(e.find("bus[0].gpio.power_cycle_after"), std::string::npos) << e;
}

// Fake lines handed out by the opener, kept for the test to inspect.
struct FakeLines {
  std::mutex mu;
  std::map<unsigned, drivers::FakeOutputLine*> by_offset;
  std::vector<drivers::GpioLineConfig> requested;

  GpioLineOpener opener() {
    return [this](const drivers::GpioLineConfig& c)
               -> drivers::DriverResult<std::unique_ptr<drivers::OutputLine>> {
      auto line = std::make_unique<drivers::FakeOutputLine>(c.name, c.initial_active);
      std::lock_guard lock(mu);
      requested.push_back(c);
      by_offset[c.offset] = line.get();
      return std::unique_ptr<drivers::OutputLine>(std::move(line));
    };
  }
};

template <class Pred>
bool eventually(Pred pred, std::chrono::milliseconds timeout) {
  return plumb::testing::eventually(pred, timeout, 20ms);
}

TEST(GpioWiring, RuntimeBindsDeReIntoEveryRequestAndCyclesThePowerLine) {
  TempDir dir;
  sim::BusSpec spec;
  spec.name = "bus0";
  spec.baud = 115200;
  sim::SensorSpec w;
  w.id = "w";
  w.preset = "jingyan-tll90s";
  w.address = 1;
  w.noise_deg = 0.0;
  spec.sensors.push_back(w);
  auto simbus = sim::SimBus::create(spec, 1, dir / "bus0");
  ASSERT_TRUE(simbus) << simbus.error().message;
  (*simbus)->start();

  const std::string gpio = R"([bus.gpio]
chip = "gpiochip-test"
de_re_line = 17
power_line = 27
power_active_low = true
power_cycle_after = 2
power_off_ms = 80
power_settle_ms = 50
power_min_interval_ms = 0
)";
  // "ghost" (address 9) never answers: it fails, and after 2 failures the switch is cycled.
  const std::string text =
      kHead + serial_bus(dir / "bus0", gpio) +
      "[[sensor]]\nid = \"w\"\nbus = \"bus0\"\nlevel = \"L1\"\ndriver = \"jingyan-tll90s\"\n"
      "address = 1\npoll_interval_ms = 100\n"
      "[[sensor]]\nid = \"ghost\"\nbus = \"bus0\"\nlevel = \"L1\"\ndriver = \"jingyan-tll90s\"\n"
      "address = 9\npoll_interval_ms = 100\n"
      "[storage]\npath = \"" +
      dir / "plumb.db" + "\"\n[socket]\npath = \"" + dir / "s.sock" + "\"\n";
  auto cfg = config::parse(text, "t.toml");
  ASSERT_TRUE(cfg) << cfg.error().message();
  FakeLines fakes;
  RuntimeOptions opts;
  opts.open_gpio_line = fakes.opener();
  auto rt = Runtime::start(std::move(*cfg), opts);
  ASSERT_TRUE(rt) << rt.error().message;

  {
    std::lock_guard lock(fakes.mu);
    ASSERT_EQ(fakes.requested.size(), 2u);
    for (const auto& c : fakes.requested) {
      EXPECT_EQ(c.chip, "gpiochip-test");
      if (c.offset == 17) {
        EXPECT_FALSE(c.initial_active);  // receive until a request goes out
        EXPECT_FALSE(c.active_low);
      } else {
        EXPECT_EQ(c.offset, 27u);
        EXPECT_TRUE(c.initial_active);  // sensors powered from the start
        EXPECT_TRUE(c.active_low);
      }
    }
  }
  drivers::FakeOutputLine* de = fakes.by_offset.at(17);
  drivers::FakeOutputLine* power = fakes.by_offset.at(27);
  const auto readings_of_w = [&] {
    for (const auto& v : (*rt)->sensors())
      if (v.id == "w") return v.readings;
    return std::uint64_t{0};
  };
  ASSERT_TRUE(eventually([&] { return power->changes().size() >= 2 && readings_of_w() >= 3; }, 30s))
      << "power changes " << power->changes().size() << ", readings " << readings_of_w();
  (*rt)->stop();

  // Power: off, then on again at least off_ms later (the poller times it from the change).
  const auto p = power->changes();
  ASSERT_GE(p.size(), 2u);
  EXPECT_FALSE(p[0].active);
  EXPECT_TRUE(p[1].active);
  EXPECT_GE(p[1].mono_ns - p[0].mono_ns, 80 * kNsPerMs);

  // DE/RE: raised before each request and dropped after it; one pair per transaction,
  // answered or not. Choosing the RTS mode when the port opens drops it once (receive).
  const auto d = de->changes();
  int pairs = 0;
  for (std::size_t i = 0; i < d.size(); ++i) {
    if (!d[i].active) continue;
    ASSERT_LT(i + 1, d.size()) << "DE left active at the end";
    ASSERT_FALSE(d[i + 1].active) << "DE raised twice at " << i;
    // The request's 8 bytes at 115200 baud take 0.69 ms; libmodbus holds DE for them.
    EXPECT_GE(d[i + 1].mono_ns - d[i].mono_ns, 8 * 86'800) << i;
    ++pairs;
  }
  EXPECT_GE(pairs, 5);
  EXPECT_FALSE(de->get());
  (*simbus)->stop();
}

TEST(GpioWiring, MissingGpioChipIsAnErrorNamingTheBusAndChip) {
  if (drivers::gpio_chip_present()) {
    GTEST_SKIP() << "this machine has a /dev/gpiochip*; the absent chip below might resolve";
  }
  TempDir dir;
  const std::string text =
      kHead + serial_bus("/dev/ttyS1", "[bus.gpio]\nchip = \"gpiochip7\"\nde_re_line = 17\n") +
      "[[sensor]]\nid = \"w\"\nbus = \"bus0\"\nlevel = \"L1\"\ndriver = \"jingyan-tll90s\"\n"
      "[storage]\npath = \"" +
      dir / "plumb.db" + "\"\n";
  auto cfg = config::parse(text, "t.toml");
  ASSERT_TRUE(cfg) << cfg.error().message();
  auto rt = Runtime::start(std::move(*cfg));  // the libgpiod opener
  ASSERT_FALSE(rt);
  const std::string m = rt.error().message;
  EXPECT_NE(m.find("bus bus0: GPIO de_re_line (chip 'gpiochip7', line 17)"), std::string::npos)
      << m;
  EXPECT_NE(m.find("no GPIO chip 'gpiochip7'"), std::string::npos) << m;
}

// Drives a real line only when told which one is safe to toggle.
TEST(GpioWiring, RealChipLineOrSkip) {
  const char* chip = std::getenv("PLUMB_TEST_GPIO_CHIP");
  const char* line = std::getenv("PLUMB_TEST_GPIO_LINE");
  if (!drivers::gpio_chip_present()) GTEST_SKIP() << "no /dev/gpiochip* here (no gpio-sim)";
  if (chip == nullptr || line == nullptr)
    GTEST_SKIP() << "set PLUMB_TEST_GPIO_CHIP and PLUMB_TEST_GPIO_LINE to a line safe to toggle";
  drivers::GpioLineConfig c;
  c.chip = chip;
  c.offset = static_cast<unsigned>(std::atoi(line));
  auto l = libgpiod_line_opener()(c);
  ASSERT_TRUE(l) << l.error().message;
  EXPECT_TRUE((*l)->set(true));
  EXPECT_TRUE((*l)->get());
  EXPECT_TRUE((*l)->set(false));
  EXPECT_FALSE((*l)->get());
}

TEST(CanWiring, AbsentInterfacesFailClearlyAndNameThemselves) {
  const std::string sensor =
      "[[sensor]]\nid = \"s\"\nbus = \"c0\"\nlevel = \"L1\"\n"
      "driver = \"j1939-ssi\"\naddress = 128\n";
  for (const std::string iface : {"can0", "unix:/nonexistent/plumb-can"}) {
    SCOPED_TRACE(iface);
    auto cfg = config::parse(kHead +
                                 "[[bus]]\nname = \"c0\"\nprotocol = \"j1939\"\n"
                                 "interface = \"" +
                                 iface + "\"\n" + sensor,
                             "t.toml");
    ASSERT_TRUE(cfg) << cfg.error().message();
    auto w = wire_bus(*cfg, cfg->buses.at(0), libgpiod_line_opener());
    ASSERT_TRUE(w) << w.error().message;
    EXPECT_NE(w->description.find("j1939 on " + iface), std::string::npos) << w->description;
    auto o = w->poller->bus().open();
    if (o) GTEST_SKIP() << iface << " exists here";
    EXPECT_EQ(o.error().code, drivers::DriverErrc::port_unavailable) << o.error().message;
    const std::string name = iface.rfind("unix:", 0) == 0 ? iface.substr(5) : iface;
    EXPECT_NE(o.error().message.find(name), std::string::npos) << o.error().message;
    // The poll path reports the same, as a failed reading rather than an exception.
    auto r = w->poller->bus().poll(0, mono_now() + 100ms);
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().code, drivers::DriverErrc::port_unavailable);
  }
}

}  // namespace
}  // namespace plumb::daemon
