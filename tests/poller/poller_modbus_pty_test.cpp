// SPDX-License-Identifier: Apache-2.0
// BusPoller over the real libmodbus driver against an in-test RTU responder on a pty.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <pty.h>
#include <termios.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <iostream>
#include <thread>

#include "fake_bus.hpp"
#include "plumb/drivers/modbus_codec.hpp"
#include "plumb/drivers/serial_port.hpp"
#include "plumb/poller/bus_poller.hpp"
#include "rtu_responder.hpp"

namespace plumb::poller {
namespace {

constexpr std::int64_t kSlackMs = 25;  // scheduling noise on a loaded 2-core machine
using test::fmt_id;
using test::kGood;
using test::kSilent;
using test::kTrickle;
using test::open_pty;
using test::Pty;
using test::Responder;

std::unique_ptr<drivers::Bus> make_modbus(const std::string& path,
                                          const std::vector<std::uint8_t>& addresses,
                                          std::int64_t byte_timeout_ms = 500) {
  drivers::BusOptions bo;
  bo.byte_timeout_ms = byte_timeout_ms;
  bo.protocol = "modbus-rtu";
  bo.serial.device = path;
  bo.serial.baud = 115200;
  bo.rs485_mode = false;  // a pty has no RS-485 ioctl (docs/devices.md §1)
  auto bus = drivers::make_bus(bo);
  EXPECT_TRUE(bus.has_value()) << bus.error().message;
  for (auto a : addresses) {
    drivers::SensorOptions so;
    so.id = fmt_id(a);
    so.driver = "witmotion-wt901c-485";
    so.address = a;
    auto r = (*bus)->add_sensor(so);
    EXPECT_TRUE(r.has_value()) << r.error().message;
  }
  return std::move(*bus);
}

TEST(PollerModbusPty, HealthySlaveKeepsItsRateBesideASilentOne) {
  Pty pty = open_pty();
  Responder responder(pty.master.get());
  PollerOptions opt;
  opt.name = "pty";
  opt.transaction_deadline_ms = 60;
  opt.faulted_after = 1000;  // keep the silent slave costing a deadline every cycle
  std::vector<SensorPlan> plans(2);
  plans[0].bus_index = 0;  // the silent one first: it delays the good one when both are due
  plans[0].interval_ms = 130;
  plans[1].bus_index = 1;
  plans[1].interval_ms = 100;
  auto made = BusPoller::create(make_modbus(pty.slave_path, {kSilent, kGood}), opt, plans);
  ASSERT_TRUE(made.has_value()) << made.error().message;
  auto& poller = **made;
  test::StallProbe probe;
  const std::int64_t t0 = monotonic_ns();
  poller.start();
  test::sleep_ms(1600);
  poller.stop();
  probe.stop();

  std::vector<RawReading> rs;
  poller.readings().drain(rs);
  // 16 at 100 ms; the gap bound below is the real check, this one only needs a series.
  ASSERT_GE(rs.size(), 8u);
  std::int64_t worst = rs.front().time.mono_ns - t0;
  for (std::size_t k = 0; k < rs.size(); ++k) {
    EXPECT_EQ(rs[k].sensor_id, fmt_id(kGood));
    EXPECT_NEAR(rs[k].x_deg, 10.0, 0.01);
    EXPECT_NEAR(rs[k].y_deg, -5.0, 0.01);
    ASSERT_TRUE(rs[k].temperature_c.has_value());
    EXPECT_NEAR(*rs[k].temperature_c, 21.5, 1e-9);
    if (k > 0) worst = std::max(worst, rs[k].time.mono_ns - rs[k - 1].time.mono_ns);
  }
  std::cout << "[ measure ] Modbus/pty: " << rs.size() << " readings, worst gap "
            << static_cast<double>(worst) / 1e6
            << " ms (bound interval 100 + deadline 60 ms; worst process stall "
            << static_cast<double>(probe.worst_ns()) / 1e6 << " ms)\n";
  EXPECT_LE(worst, (100 + 60) * kNsPerMs + probe.slack_ns(kSlackMs));
  const auto st = poller.status();
  EXPECT_EQ(st[0].state, SensorState::degraded);
  EXPECT_NE(st[0].last_error.find("timeout"), std::string::npos) << st[0].last_error;
  EXPECT_EQ(st[1].state, SensorState::ok);
  EXPECT_GE(st[0].attempts, 10u);
}

// libmodbus restarts its byte timeout on every byte (docs/devices.md §1): a slave that trickles
// its reply byte by byte (13 bytes at 15 ms, ~195 ms) held a 60 ms transaction for
// 183-288 ms through modbus_read_registers. The driver now reads the reply itself, bounded
// by the deadline as a whole: the transaction ends at the deadline as a timeout, and a good
// slave polled next is answered (the cut-off tail is drained first).
TEST(PollerModbusPty, TricklingSlaveIsCutOffAtTheDeadline) {
  Pty pty = open_pty();
  Responder responder(pty.master.get());
  responder.trickle_byte_ms = 15;
  PollerOptions opt;
  opt.transaction_deadline_ms = 60;
  opt.retries_per_cycle = 0;
  std::vector<SensorPlan> plans(2);
  plans[0].bus_index = 0;
  plans[0].interval_ms = 60'000;  // polled once here: while it dribbles, the line is its
  plans[1].bus_index = 1;
  plans[1].interval_ms = 200;
  auto made = BusPoller::create(make_modbus(pty.slave_path, {kTrickle, kGood}, 20), opt, plans);
  ASSERT_TRUE(made.has_value());
  auto& poller = **made;
  test::StallProbe probe;
  const MonoTime t0 = mono_now();
  poller.run_once(t0);  // the trickling slave first (earliest due, lowest index)
  const std::int64_t took = (mono_now() - t0).count();
  probe.stop();
  std::cout << "[ measure ] trickling slave: transaction " << static_cast<double>(took) / 1e6
            << " ms against a 60 ms deadline\n";
  EXPECT_LE(took, 60 * kNsPerMs + probe.slack_ns(kSlackMs));
  auto st = poller.status();
  EXPECT_EQ(st[0].failures, 1u);
  EXPECT_NE(st[0].last_error.find("incomplete reply"), std::string::npos) << st[0].last_error;
  EXPECT_NE(st[0].last_error.find("transaction deadline"), std::string::npos) << st[0].last_error;
  // The good slave is due too. The slave keeps dribbling the cut-off reply (the responder
  // answers one request at a time): the bus waits for a byte timeout of silence before its
  // next request, so the good slave is read cleanly once the tail is over.
  std::vector<RawReading> rs;
  const MonoTime give_up = mono_now() + std::chrono::seconds(5);
  while (rs.empty() && mono_now() < give_up) {
    const MonoTime next = poller.run_once(mono_now());
    poller.readings().drain(rs);
    const auto wait_ms = std::chrono::duration_cast<Millis>(next - mono_now()).count();
    test::sleep_ms(std::clamp<std::int64_t>(wait_ms, 1, 100));
  }
  ASSERT_FALSE(rs.empty()) << poller.status()[1].last_error;
  EXPECT_EQ(rs[0].sensor_id, fmt_id(kGood));
  EXPECT_NEAR(rs[0].x_deg, 10.0, 0.01);
}

}  // namespace
}  // namespace plumb::poller
