// SPDX-License-Identifier: Apache-2.0
// Real libmodbus and the BCD driver against plumbsim over ptys: every preset, every fault.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <memory>
#include <string>
#include <thread>

#include "plumb/drivers/driver.hpp"
#include "plumb/drivers/presets.hpp"
#include "plumb/poller/bus_poller.hpp"
#include "plumb/sim/sim_bus.hpp"
#include "plumb/time.hpp"
#include "temp_dir.hpp"

namespace plumb {
namespace {

using namespace std::chrono_literals;

using drivers::DriverErrc;
using sim::FaultKind;

constexpr std::int64_t kResponseTimeoutMs = 100;
constexpr std::int64_t kByteTimeoutMs = 20;
// Slack on top of the configured timeouts for scheduling (and ASan) before we call it a hang.
constexpr std::int64_t kSlackMs = 150;
// Delay of a late_reply fault: past the response timeout, so the poll times out.
constexpr std::int64_t kLateMs = 160;

// A per-rig directory for the --link-dir style symlink: pty numbers are reused by other
// processes (ctest -j), so a disconnect test must reopen by a stable link, as the daemon does.
struct LinkDir : plumb::testing::TempDir {
  LinkDir() : TempDir("plumb-drv-test") {}
};
struct Rig {
  std::unique_ptr<LinkDir> dir;
  std::unique_ptr<sim::SimBus> sim;
  std::unique_ptr<drivers::Bus> bus;
};

sim::SensorSpec sensor_spec(const std::string& preset, int address) {
  sim::SensorSpec s;
  s.id = preset;
  s.preset = preset;
  s.address = address;
  s.tilt.x_deg = 1.2345;
  s.tilt.y_deg = -0.5432;
  s.noise_deg = 0.0;
  s.late_ms = kLateMs;
  s.disconnect_ms = 250;
  s.temperature.mean_c = 21.5;
  if (preset == "modbus-generic") s.generic_scale = 0.01;
  return s;
}

// The options of a bus on `device` with the tests' response and byte timeouts.
drivers::BusOptions bus_options(const std::string& protocol, const std::string& device) {
  drivers::BusOptions o;
  o.protocol = protocol;
  o.serial.device = device;
  o.response_timeout_ms = kResponseTimeoutMs;
  o.byte_timeout_ms = kByteTimeoutMs;
  return o;
}

Rig make_rig(const std::vector<sim::SensorSpec>& sensors, const std::string& protocol,
             std::map<std::string, std::string> options = {}) {
  sim::BusSpec spec;
  spec.name = "test";
  spec.sensors = sensors;
  auto dir = std::make_unique<LinkDir>();
  auto s = sim::SimBus::create(spec, 42, *dir / "bus");
  EXPECT_TRUE(s) << (s ? "" : s.error().message);
  Rig rig{std::move(dir), std::move(s).value(), nullptr};
  rig.sim->start();
  rig.bus = drivers::make_bus(bus_options(protocol, rig.sim->path())).value();
  for (const auto& sp : sensors) {
    drivers::SensorOptions so{sp.id, sp.preset, sp.address, options};
    if (sp.preset == "modbus-generic" && options.empty()) so.options = {{"scale", "0.01"}};
    auto idx = rig.bus->add_sensor(so);
    EXPECT_TRUE(idx) << (idx ? "" : idx.error().message);
  }
  return rig;
}

// One poll, asserting it ends in time.
drivers::DriverResult<RawReading> timed_poll(drivers::Bus& bus, std::size_t i) {
  const std::int64_t t0 = monotonic_ns();
  auto r = bus.poll(i, mono_time(t0) + 2s);
  const std::int64_t ms = (monotonic_ns() - t0) / kNsPerMs;
  EXPECT_LE(ms, kResponseTimeoutMs + kByteTimeoutMs + kSlackMs) << "poll took " << ms << " ms";
  return r;
}

// Polls until a good reading or `tries` run out.
bool recovers(drivers::Bus& bus, std::size_t i, int tries) {
  for (int k = 0; k < tries; ++k) {
    auto r = timed_poll(bus, i);
    if (r) return true;
  }
  return false;
}

struct PresetCase {
  std::string preset;
  int address;
  std::string protocol;
  double resolution_deg;
  bool has_temperature;
};

const std::vector<PresetCase>& preset_cases() {
  static const std::vector<PresetCase> c{
      {"witmotion-wt901c-485", 0x50, "modbus-rtu", 180.0 / 32768.0, true},
      {"jingyan-tll90s", 1, "modbus-rtu", 0.001, false},
      {"modbus-generic", 7, "modbus-rtu", 0.01, false},
      {"bewis-lis344", 0, "bcd", 0.01, false},
      {"bewis-bwm826", 0, "bcd", 0.0001, false},
      {"rion-sca126t", 0, "bcd", 0.01, true},
  };
  return c;
}

void PrintTo(const PresetCase& c, std::ostream* os) { *os << c.preset; }

class PresetTest : public ::testing::TestWithParam<PresetCase> {};

TEST_P(PresetTest, ReadsTheTrueTiltWithinTheDeviceQuantisation) {
  const auto& c = GetParam();
  auto rig = make_rig({sensor_spec(c.preset, c.address)}, c.protocol);
  for (int k = 0; k < 3; ++k) {
    auto r = timed_poll(*rig.bus, 0);
    ASSERT_TRUE(r) << r.error().message;
    EXPECT_NEAR(r->x_deg, 1.2345, c.resolution_deg / 2 + 1e-9);
    EXPECT_NEAR(r->y_deg, -0.5432, c.resolution_deg / 2 + 1e-9);
    EXPECT_EQ(r->sensor_id, c.preset);
    EXPECT_GT(r->time.utc_ns, 0);
    EXPECT_GT(r->time.mono_ns, 0);
    EXPECT_EQ(r->temperature_c.has_value(), c.has_temperature);
    if (c.has_temperature) {
      EXPECT_NEAR(*r->temperature_c, 21.5, 0.01);
    }
  }
  EXPECT_EQ(rig.sim->config_commands(), 0);  // only read commands were sent
}

TEST_P(PresetTest, EveryFaultGivesItsTypedErrorAndRecovers) {
  const auto& c = GetParam();
  const bool modbus = c.protocol == "modbus-rtu";
  auto rig = make_rig({sensor_spec(c.preset, c.address)}, c.protocol);
  ASSERT_TRUE(timed_poll(*rig.bus, 0));

  struct Expect {
    FaultKind kind;
    std::vector<DriverErrc> codes;
  };
  const std::vector<Expect> cases{
      {FaultKind::no_reply, {DriverErrc::timeout}},
      {FaultKind::late_reply, {DriverErrc::timeout}},
      {FaultKind::crc_error, {DriverErrc::checksum}},
      // libmodbus 3.1.6 reports a frame cut short as ETIMEDOUT: it cannot tell it from silence.
      {FaultKind::truncated, {modbus ? DriverErrc::timeout : DriverErrc::framing}},
      {FaultKind::garbage,
       {DriverErrc::checksum, DriverErrc::framing, DriverErrc::wrong_address, DriverErrc::timeout,
        DriverErrc::modbus_exception}},
      {FaultKind::wrong_address, {DriverErrc::wrong_address}},
  };
  for (const auto& e : cases) {
    SCOPED_TRACE(sim::to_string(e.kind));
    rig.sim->inject(c.address, e.kind, 1);
    const std::int64_t t0 = monotonic_ns();
    auto r = timed_poll(*rig.bus, 0);
    ASSERT_FALSE(r);
    EXPECT_NE(std::find(e.codes.begin(), e.codes.end(), r.error().code), e.codes.end())
        << "got " << drivers::to_string(r.error().code) << ": " << r.error().message;
    if (e.kind == FaultKind::late_reply) {
      // Neither Modbus RTU nor the BCD protocol carries a transaction id: a reply that comes
      // after the next request has gone out is indistinguishable from that request's reply
      // (same slave, same values, ~late_ms old), and the genuine reply then trails behind it
      // into the poll after. Let the late frame land so the next request's flush drops it;
      // otherwise, on a loaded machine, the crc_error request below reads a stale good frame.
      const std::int64_t left_ns = t0 + (kLateMs + kSlackMs) * kNsPerMs - monotonic_ns();
      if (left_ns > 0) std::this_thread::sleep_for(std::chrono::nanoseconds(left_ns));
    }
    ASSERT_TRUE(recovers(*rig.bus, 0, 4));
  }
  // Stuck value: readings still arrive, identical while the fault lasts.
  rig.sim->inject(c.address, FaultKind::stuck_value, 3);
  auto a = timed_poll(*rig.bus, 0);
  auto b = timed_poll(*rig.bus, 0);
  ASSERT_TRUE(a);
  ASSERT_TRUE(b);
  EXPECT_EQ(a->x_deg, b->x_deg);
  EXPECT_EQ(a->y_deg, b->y_deg);
  EXPECT_EQ(rig.sim->config_commands(), 0);
}

TEST_P(PresetTest, DisconnectIsReportedAndTheBusReopens) {
  const auto& c = GetParam();
  auto rig = make_rig({sensor_spec(c.preset, c.address)}, c.protocol);
  ASSERT_TRUE(timed_poll(*rig.bus, 0));
  rig.sim->disconnect_for(300);
  // Within the outage: port_unavailable (hang-up or no such path) or timeout.
  bool saw_error = false;
  for (int k = 0; k < 3 && !saw_error; ++k) {
    auto r = timed_poll(*rig.bus, 0);
    if (!r) {
      saw_error = true;
      const auto code = r.error().code;
      EXPECT_TRUE(code == DriverErrc::port_unavailable || code == DriverErrc::timeout)
          << drivers::to_string(code) << ": " << r.error().message;
    }
  }
  EXPECT_TRUE(saw_error);
  // The bus reopens by the link (re-pointed by plumbsim to the new pty) on a later poll.
  const std::int64_t give_up = monotonic_ns() + 3 * kNsPerS;
  bool back = false;
  while (!back && monotonic_ns() < give_up) {
    auto r = rig.bus->poll(0, mono_now() + 1s);
    back = static_cast<bool>(r);
    if (!back) {
      timespec ts{0, 20'000'000};
      nanosleep(&ts, nullptr);
    }
  }
  EXPECT_TRUE(back);
}

INSTANTIATE_TEST_SUITE_P(AllPresets, PresetTest, ::testing::ValuesIn(preset_cases()),
                         [](const auto& param_info) {
                           std::string n = param_info.param.preset;
                           for (auto& ch : n)
                             if (ch == '-') ch = '_';
                           return n;
                         });

TEST(DriverSim, SeveralSensorsShareOneBus) {
  auto rig = make_rig({sensor_spec("witmotion-wt901c-485", 0x50), sensor_spec("jingyan-tll90s", 1),
                       sensor_spec("modbus-generic", 7)},
                      "modbus-rtu");
  for (int round = 0; round < 2; ++round)
    for (std::size_t i = 0; i < 3; ++i) {
      auto r = timed_poll(*rig.bus, i);
      ASSERT_TRUE(r) << r.error().message;
      EXPECT_NEAR(r->x_deg, 1.2345, 0.006);
    }
  EXPECT_EQ(rig.sim->requests_to(0x50), 2);
  // The JingYan's first poll reads its mode and unit registers first (docs/devices.md).
  EXPECT_EQ(rig.sim->requests_to(1), 3);
  EXPECT_EQ(rig.sim->requests_to(7), 2);
}

TEST(DriverSim, RecoveredFlagAfterAFault) {
  auto rig = make_rig({sensor_spec("rion-sca126t", 0)}, "bcd");
  ASSERT_TRUE(timed_poll(*rig.bus, 0));
  rig.sim->inject(0, FaultKind::crc_error, 1);
  ASSERT_FALSE(timed_poll(*rig.bus, 0));
  auto r = timed_poll(*rig.bus, 0);
  ASSERT_TRUE(r);
  EXPECT_TRUE(r->quality & kQualityRecovered);
  auto r2 = timed_poll(*rig.bus, 0);
  ASSERT_TRUE(r2);
  EXPECT_FALSE(r2->quality & kQualityRecovered);
}

TEST(DriverSim, ModbusExceptionCodes) {
  // The simulated generic device serves input registers (0x04); reading holding registers
  // (0x03) is "illegal function" (1), reading past its registers "illegal data address" (2).
  auto s = sensor_spec("modbus-generic", 7);
  s.generic_function = 4;
  auto rig = make_rig({s}, "modbus-rtu", {{"scale", "0.01"}, {"function", "3"}});
  auto r = timed_poll(*rig.bus, 0);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, DriverErrc::modbus_exception);
  EXPECT_EQ(r.error().modbus_exception, 1);
  auto rig2 =
      make_rig({s}, "modbus-rtu", {{"scale", "0.01"}, {"function", "4"}, {"start_register", "10"}});
  auto r2 = timed_poll(*rig2.bus, 0);
  ASSERT_FALSE(r2);
  EXPECT_EQ(r2.error().code, DriverErrc::modbus_exception);
  EXPECT_EQ(r2.error().modbus_exception, 2);
}

TEST(DriverSim, ValueOutsideTheDeviceRange) {
  auto s = sensor_spec("rion-sca126t", 0);
  s.tilt.x_deg = 25.0;
  auto rig = make_rig({s}, "bcd", {{"min_deg", "-15"}, {"max_deg", "15"}});
  auto r = timed_poll(*rig.bus, 0);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, DriverErrc::out_of_range);
  auto w = sensor_spec("witmotion-wt901c-485", 0x50);
  w.tilt.y_deg = -40.0;
  auto rig2 = make_rig({w}, "modbus-rtu", {{"min_deg", "-30"}, {"max_deg", "30"}});
  auto r2 = timed_poll(*rig2.bus, 0);
  ASSERT_FALSE(r2);
  EXPECT_EQ(r2.error().code, DriverErrc::out_of_range);
}

TEST(DriverSim, APortHeldByAnotherOwnerIsRefused) {
  for (const std::string proto : {"modbus-rtu", "bcd"}) {
    auto rig = make_rig(
        {sensor_spec(proto == "bcd" ? "bewis-lis344" : "jingyan-tll90s", proto == "bcd" ? 0 : 1)},
        proto);
    ASSERT_TRUE(rig.bus->open());
    drivers::BusOptions o;
    o.protocol = proto;
    o.serial.device = rig.sim->path();
    auto other = drivers::make_bus(o).value();
    auto s = other->open();
    ASSERT_FALSE(s);
    EXPECT_EQ(s.error().code, DriverErrc::port_busy) << s.error().message;
    rig.bus->close();
    EXPECT_TRUE(other->open());
  }
}

TEST(DriverSim, DeadlineBoundsThePoll) {
  auto s = sensor_spec("jingyan-tll90s", 1);
  auto rig = make_rig({s}, "modbus-rtu");
  rig.sim->inject(1, FaultKind::no_reply, 1);
  const std::int64_t t0 = monotonic_ns();
  auto r = rig.bus->poll(0, mono_time(t0) + 30ms);  // tighter than the 100 ms response timeout
  const std::int64_t ms = (monotonic_ns() - t0) / kNsPerMs;
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, DriverErrc::timeout);
  EXPECT_LT(ms, 30 + kSlackMs);
}

TEST(DriverSim, MissingPortIsUnavailable) {
  drivers::BusOptions o;
  o.protocol = "bcd";
  o.serial.device = "/nonexistent/tty";
  auto bus = drivers::make_bus(o).value();
  ASSERT_TRUE(bus->add_sensor({"s", "bewis-lis344", 0, {}}));
  auto r = bus->poll(0, mono_now() + 1s);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, DriverErrc::port_unavailable);
  o.protocol = "modbus-rtu";
  auto mb = drivers::make_bus(o).value();
  EXPECT_EQ(mb->open().error().code, DriverErrc::port_unavailable);
}

}  // namespace
}  // namespace plumb

namespace plumb {
namespace {

using namespace std::chrono_literals;

TEST(DriverSimScript, ScriptedFaultsByRequestCount) {
  auto s = sensor_spec("bewis-lis344", 0);
  s.faults.push_back({FaultKind::crc_error, 0, 0, 2, 2});
  auto rig = make_rig({s}, "bcd");
  std::vector<bool> ok;
  for (int k = 0; k < 5; ++k) ok.push_back(static_cast<bool>(timed_poll(*rig.bus, 0)));
  EXPECT_EQ(ok, (std::vector<bool>{true, true, false, false, true}));
}

TEST(DriverSimScript, RandomFaultsRepeatWithTheSeed) {
  auto run = [] {
    auto s = sensor_spec("jingyan-tll90s", 1);
    s.random_faults = {0.4, {FaultKind::crc_error, FaultKind::wrong_address}};
    auto rig = make_rig({s}, "modbus-rtu");
    std::vector<int> faults;
    for (int k = 0; k < 12; ++k) (void)timed_poll(*rig.bus, 0);
    for (const auto& e : rig.sim->exchanges()) faults.push_back(static_cast<int>(e.fault));
    return faults;
  };
  const auto a = run();
  const auto b = run();
  EXPECT_EQ(a, b);
  EXPECT_NE(std::count(a.begin(), a.end(), 0), static_cast<long>(a.size()));  // some faults
}

TEST(DriverSimTiming, ByteTimingMakesTheLineRate) {
  // 9600 8N1, 4 registers, zero turnaround: (8 + 3.5 + 13 + 3.5) characters of 10 bits
  // = 29.2 ms per transaction (docs/devices.md §1 with 10-bit characters); lower bound only.
  auto s = sensor_spec("witmotion-wt901c-485", 0x50);
  sim::BusSpec spec;
  spec.name = "timed";
  spec.byte_timing = true;
  spec.sensors = {s};
  auto sb = sim::SimBus::create(spec, 1).value();
  sb->start();
  drivers::BusOptions o;
  o.protocol = "modbus-rtu";
  o.serial.device = sb->path();
  auto bus = drivers::make_bus(o).value();
  ASSERT_TRUE(bus->add_sensor({"w", "witmotion-wt901c-485", 0x50, {}}));
  ASSERT_TRUE(bus->poll(0, mono_now() + 1s));
  const std::int64_t t0 = monotonic_ns();
  for (int k = 0; k < 5; ++k) ASSERT_TRUE(bus->poll(0, mono_now() + 1s));
  const double per_ms = static_cast<double>(monotonic_ns() - t0) / 5e6;
  EXPECT_GE(per_ms, 28.0);
}

TEST(DriverSimTiming, InterRequestPauseIsKept) {
  auto s = sensor_spec("rion-sca126t", 0);
  sim::BusSpec spec;
  spec.name = "pause";
  spec.sensors = {s};
  auto sb = sim::SimBus::create(spec, 1).value();
  sb->start();
  drivers::BusOptions o;
  o.protocol = "bcd";
  o.serial.device = sb->path();
  o.inter_request_pause_ms = 40;
  auto bus = drivers::make_bus(o).value();
  ASSERT_TRUE(bus->add_sensor({"r", "rion-sca126t", 0, {}}));
  ASSERT_TRUE(bus->poll(0, mono_now() + 1s));
  const std::int64_t t0 = monotonic_ns();
  ASSERT_TRUE(bus->poll(0, mono_now() + 1s));
  ASSERT_TRUE(bus->poll(0, mono_now() + 1s));
  EXPECT_GE(monotonic_ns() - t0, 2 * 40 * kNsPerMs - 2 * kNsPerMs);
  const auto ex = sb->exchanges();
  ASSERT_EQ(ex.size(), 3u);
  EXPECT_GE(ex[2].mono_ns - ex[1].mono_ns, 39 * kNsPerMs);
}

}  // namespace
}  // namespace plumb

namespace plumb {
namespace {

TEST(DriverSimScript, TimeScriptedFaultFailsThenRecovers) {
  // The demo's "one sensor fails and recovers", in miniature: no reply for the first 0.3 s.
  auto s = sensor_spec("witmotion-wt901c-485", 0x50);
  s.faults.push_back({FaultKind::no_reply, 0.0, 0.3, -1, 0});
  auto rig = make_rig({s}, "modbus-rtu");
  auto first = timed_poll(*rig.bus, 0);
  ASSERT_FALSE(first);
  EXPECT_EQ(first.error().code, DriverErrc::timeout);
  const std::int64_t give_up = monotonic_ns() + 2 * kNsPerS;
  bool back = false;
  while (!back && monotonic_ns() < give_up) back = static_cast<bool>(timed_poll(*rig.bus, 0));
  EXPECT_TRUE(back);
}

TEST(DriverSimScript, BusLevelScriptedDisconnect) {
  auto s = sensor_spec("bewis-bwm826", 0);
  sim::BusSpec spec;
  spec.name = "disc";
  spec.sensors = {s};
  spec.faults.push_back({FaultKind::disconnect, 0.2, 0.3, -1, 0});
  LinkDir dir;
  auto sb = sim::SimBus::create(spec, 5, dir / "bus").value();
  sb->start();
  auto bus = drivers::make_bus(bus_options("bcd", sb->path())).value();
  ASSERT_TRUE(bus->add_sensor({"b", "bewis-bwm826", 0, {}}));
  int good = 0, bad = 0, good_after_bad = 0;
  const std::int64_t end = monotonic_ns() + 1200 * kNsPerMs;
  while (monotonic_ns() < end) {
    auto r = timed_poll(*bus, 0);
    if (r) {
      ++good;
      if (bad > 0) ++good_after_bad;
    } else {
      ++bad;
      EXPECT_TRUE(r.error().code == DriverErrc::port_unavailable ||
                  r.error().code == DriverErrc::timeout)
          << r.error().message;
      timespec ts{0, 20'000'000};
      nanosleep(&ts, nullptr);
    }
  }
  EXPECT_GT(good, 0);
  EXPECT_GT(bad, 0);
  EXPECT_GT(good_after_bad, 0);
}

}  // namespace
}  // namespace plumb

namespace plumb {
namespace {

using namespace std::chrono_literals;

TEST(DriverSimDirection, DeReHookWrapsEveryRequest) {
  for (const std::string proto : {"modbus-rtu", "bcd"}) {
    SCOPED_TRACE(proto);
    const std::string preset = proto == "bcd" ? "rion-sca126t" : "jingyan-tll90s";
    const int address = proto == "bcd" ? 0 : 1;
    auto rig = make_rig({sensor_spec(preset, address)}, proto);
    auto changes = std::make_shared<std::vector<bool>>();
    drivers::BusOptions o;
    o.protocol = proto;
    o.serial.device = rig.sim->path();
    o.response_timeout_ms = kResponseTimeoutMs;
    o.direction = [changes](bool tx) { changes->push_back(tx); };
    auto bus = drivers::make_bus(o).value();
    ASSERT_TRUE(bus->add_sensor({"d", preset, address, {}}));
    for (int k = 0; k < 3; ++k) ASSERT_TRUE(bus->poll(0, mono_now() + 1s));
    // libmodbus also sets the line idle (false) once when the RTS mode is chosen.
    std::vector<bool> tail(changes->end() - 6, changes->end());
    EXPECT_EQ(tail, (std::vector<bool>{true, false, true, false, true, false}));
    bus->close();
  }
}

}  // namespace
}  // namespace plumb

namespace plumb {
namespace {

using namespace std::chrono_literals;

// JingYan mode (0x0064) and unit (0x0065) registers (docs/devices.md): a device in another
// mode or unit is refused with device_setup, naming the registers, and its axes are not read.
sim::SensorSpec jingyan(int mode, int unit) {
  auto s = sensor_spec("jingyan-tll90s", 1);
  s.jingyan_mode = mode;
  s.jingyan_unit = unit;
  return s;
}

TEST(DriverSimJingYan, RightModeAndUnitAreCheckedOnceThenRead) {
  auto rig = make_rig({jingyan(1, 0)}, "modbus-rtu");
  for (int k = 0; k < 3; ++k) {
    auto r = timed_poll(*rig.bus, 0);
    ASSERT_TRUE(r) << r.error().message;
    EXPECT_NEAR(r->x_deg, 1.2345, 0.0005 + 1e-9);
  }
  EXPECT_EQ(rig.sim->requests_to(1), 4);  // one check, three reads
  EXPECT_EQ(rig.sim->config_commands(), 0);
}

TEST(DriverSimJingYan, SingleAxisModeIsRefusedNamingTheRegister) {
  auto rig = make_rig({jingyan(0, 0)}, "modbus-rtu");
  for (int k = 0; k < 3; ++k) {
    auto r = timed_poll(*rig.bus, 0);
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().code, DriverErrc::device_setup) << r.error().message;
    const auto& m = r.error().message;
    EXPECT_NE(m.find("register 0x0064 (tilt mode) = 0 (single axis), expected 1 (dual axis)"),
              std::string::npos)
        << m;
    EXPECT_EQ(m.find("0x0065"), std::string::npos) << m;  // the unit is right
    EXPECT_NE(m.find("jingyan-tll90s (slave 1)"), std::string::npos) << m;
  }
  // Every poll was the check alone: the axis registers were never read as counts.
  EXPECT_EQ(rig.sim->requests_to(1), 3);
}

TEST(DriverSimJingYan, OtherUnitsAreRefusedNamingTheRegister) {
  for (const auto& [unit, meaning] :
       {std::pair{1, "1 (mm/m)"}, std::pair{2, "2 (slope)"}, std::pair{7, "7 (undocumented)"}}) {
    SCOPED_TRACE(unit);
    auto rig = make_rig({jingyan(1, unit)}, "modbus-rtu");
    auto r = timed_poll(*rig.bus, 0);
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().code, DriverErrc::device_setup);
    EXPECT_NE(r.error().message.find(std::string("register 0x0065 (unit) = ") + meaning +
                                     ", expected 0 (deg)"),
              std::string::npos)
        << r.error().message;
  }
  auto both = make_rig({jingyan(0, 1)}, "modbus-rtu");
  auto r = timed_poll(*both.bus, 0);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("0x0064"), std::string::npos) << r.error().message;
  EXPECT_NE(r.error().message.find("0x0065"), std::string::npos) << r.error().message;
}

TEST(DriverSimJingYan, CheckedAgainOnReconnectAndAfterAFailure) {
  auto rig = make_rig({jingyan(1, 0)}, "modbus-rtu");
  ASSERT_TRUE(timed_poll(*rig.bus, 0));
  // Set up otherwise while the port stays open and every poll succeeds: not re-read.
  ASSERT_TRUE(rig.sim->set_jingyan_setup(1, 1, 1));
  ASSERT_TRUE(timed_poll(*rig.bus, 0));
  // A failed poll (the device silent, e.g. power cycled) makes the next poll check again.
  rig.sim->inject(1, FaultKind::no_reply, 1);
  ASSERT_FALSE(timed_poll(*rig.bus, 0));
  auto after_failure = timed_poll(*rig.bus, 0);
  ASSERT_FALSE(after_failure);
  EXPECT_EQ(after_failure.error().code, DriverErrc::device_setup);
  // Set up right again: readings resume (and are marked recovered).
  ASSERT_TRUE(rig.sim->set_jingyan_setup(1, 1, 0));
  auto back = timed_poll(*rig.bus, 0);
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_TRUE(back->quality & kQualityRecovered);

  // Reconnect: the port goes away and comes back with the device in single-axis mode.
  // plumbsim takes a disconnect between two exchanges, so a poll racing the request may still
  // be answered: wait until the outage shows (a failed poll), then change the mode while the
  // port is away. From then on no reading may be taken.
  rig.sim->disconnect_for(300);
  const std::int64_t outage_by = monotonic_ns() + 3 * kNsPerS;
  bool outage = false;
  while (!outage && monotonic_ns() < outage_by) outage = !rig.bus->poll(0, mono_now() + 1s);
  ASSERT_TRUE(outage) << "the simulated port never went away";
  ASSERT_TRUE(rig.sim->set_jingyan_setup(1, 0, 0));
  const std::int64_t give_up = monotonic_ns() + 3 * kNsPerS;
  bool refused = false;
  while (!refused && monotonic_ns() < give_up) {
    auto r = rig.bus->poll(0, mono_now() + 1s);
    ASSERT_FALSE(r) << "read a device in single-axis mode";
    refused = r.error().code == DriverErrc::device_setup;
    if (!refused) {
      timespec ts{0, 20'000'000};
      nanosleep(&ts, nullptr);
    }
  }
  EXPECT_TRUE(refused);
}

TEST(DriverSimJingYan, ThePollerFaultsTheSensorAtOnceWithTheMessage) {
  // The real driver and poller against plumbsim: a wrong mode is no transient failure.
  sim::BusSpec spec;
  spec.name = "poller";
  spec.sensors = {jingyan(1, 2)};
  LinkDir dir;
  auto sb = sim::SimBus::create(spec, 9, dir / "bus").value();
  sb->start();
  auto bus = drivers::make_bus(bus_options("modbus-rtu", sb->path())).value();
  ASSERT_TRUE(bus->add_sensor({"jy", "jingyan-tll90s", 1, {}}));
  poller::PollerOptions po;
  po.faulted_after = 5;
  po.backoff_initial_ms = 50;
  poller::SensorPlan plan;
  plan.interval_ms = 20;
  auto p = poller::BusPoller::create(std::move(bus), po, {plan}).value();
  p->start();
  const std::int64_t give_up = monotonic_ns() + 3 * kNsPerS;
  while (p->status()[0].attempts < 1 && monotonic_ns() < give_up) {
    timespec ts{0, 5'000'000};
    nanosleep(&ts, nullptr);
  }
  p->stop();
  const auto st = p->status()[0];
  ASSERT_GE(st.attempts, 1u);
  EXPECT_EQ(st.state, poller::SensorState::faulted);
  EXPECT_EQ(st.readings, 0u);
  EXPECT_NE(st.last_error.find("device_setup"), std::string::npos) << st.last_error;
  EXPECT_NE(st.last_error.find("register 0x0065 (unit) = 2 (slope)"), std::string::npos)
      << st.last_error;
  std::vector<poller::PollerEvent> events;
  p->events().drain(events);
  ASSERT_FALSE(events.empty());
  EXPECT_EQ(events[0].kind, poller::EventKind::state_change);
  EXPECT_EQ(events[0].from, poller::SensorState::ok);
  EXPECT_EQ(events[0].to, poller::SensorState::faulted);  // not via degraded
  std::vector<RawReading> readings;
  p->readings().drain(readings);
  EXPECT_TRUE(readings.empty());
}

}  // namespace
}  // namespace plumb
