// SPDX-License-Identifier: Apache-2.0
// Bus-rate benchmark: readings/s of plumb::drivers vs a minimal libmodbus loop vs mbpoll on
// one plumbsim bus with byte timing, as a fraction of the physical limit (bench/README.md).
#include <fcntl.h>
#include <fmt/format.h>
#include <modbus/modbus.h>
#include <signal.h>
#include <spawn.h>
#include <spdlog/spdlog.h>
#include <sys/resource.h>
#include <sys/wait.h>

#include <algorithm>
#include <cstdlib>
#include <ctime>
#include <string>
#include <vector>

#include "plumb/drivers/driver.hpp"
#include "plumb/sim/sim_bus.hpp"
#include "plumb/time.hpp"

extern char** environ;

namespace {

using plumb::kNsPerS;
using plumb::mono_now;
using plumb::monotonic_ns;

constexpr int kAddress = 0x50;          // WitMotion default slave (docs/devices.md §1)
constexpr std::uint16_t kStart = 0x3D;  // roll, pitch, yaw, temperature
constexpr std::uint16_t kCount = 4;

std::int64_t thread_cpu_ns() { return plumb::clock_ns(CLOCK_THREAD_CPUTIME_ID); }

struct Figure {
  double per_s = 0.0;
  double cpu_us_per_reading = 0.0;
  long errors = 0;
};

// Calls `read_once` (true: a reading) back to back for `seconds` of wall time: readings per
// second, and this thread's CPU time per good reading.
template <class F>
Figure measure(double seconds, F&& read_once) {
  Figure f;
  long ok = 0;
  const std::int64_t c0 = thread_cpu_ns();
  const std::int64_t t0 = monotonic_ns();
  const std::int64_t end = t0 + static_cast<std::int64_t>(seconds * 1e9);
  while (monotonic_ns() < end) {
    if (read_once())
      ++ok;
    else
      ++f.errors;
  }
  const double el = static_cast<double>(monotonic_ns() - t0) * 1e-9;
  f.per_s = static_cast<double>(ok) / el;
  f.cpu_us_per_reading =
      static_cast<double>(thread_cpu_ns() - c0) * 1e-3 / static_cast<double>(std::max(ok, 1L));
  return f;
}

Figure run_plumb(const std::string& dev, int baud, double seconds) {
  plumb::drivers::BusOptions o;
  o.protocol = "modbus-rtu";
  o.serial = {dev, baud, 'N', 8, 1};
  o.response_timeout_ms = 500;
  o.byte_timeout_ms = 100;
  auto bus = plumb::drivers::make_bus(o).value();
  (void)bus->add_sensor({"s", "witmotion-wt901c-485", kAddress, {}}).value();
  if (!bus->open()) std::abort();
  (void)bus->poll(0, mono_now() + std::chrono::seconds(1));  // warm-up
  return measure(seconds, [&] { return bool(bus->poll(0, mono_now() + std::chrono::seconds(1))); });
}

Figure run_minimal(const std::string& dev, int baud, double seconds) {
  modbus_t* ctx = modbus_new_rtu(dev.c_str(), baud, 'N', 8, 1);
  if (ctx == nullptr || modbus_connect(ctx) != 0) std::abort();
  modbus_set_slave(ctx, kAddress);
  std::uint16_t regs[kCount];
  (void)modbus_read_registers(ctx, kStart, kCount, regs);
  const Figure f =
      measure(seconds, [&] { return modbus_read_registers(ctx, kStart, kCount, regs) == kCount; });
  modbus_close(ctx);
  modbus_free(ctx);
  return f;
}

// mbpoll polls every -l ms (minimum 10 ms per its help) after each reply; it runs as a child
// for `seconds` and the simulator counts the requests it answered.
Figure run_mbpoll(plumb::sim::SimBus& sim, const std::string& dev, int baud, double seconds) {
  const long before = sim.requests_to(kAddress);
  std::vector<std::string> args{"mbpoll",
                                "-m",
                                "rtu",
                                "-b",
                                std::to_string(baud),
                                "-P",
                                "none",
                                "-a",
                                std::to_string(kAddress),
                                "-r",
                                std::to_string(kStart),
                                "-0",
                                "-c",
                                std::to_string(kCount),
                                "-l",
                                "10",
                                "-o",
                                "1",
                                "-q",
                                dev};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
  pid_t pid = -1;
  Figure f;
  if (posix_spawnp(&pid, "mbpoll", &fa, nullptr, argv.data(), environ) != 0) {
    f.per_s = -1;
    return f;
  }
  posix_spawn_file_actions_destroy(&fa);
  const std::int64_t t0 = monotonic_ns();
  timespec ts{
      static_cast<time_t>(seconds),
      static_cast<long>((seconds - static_cast<double>(static_cast<time_t>(seconds))) * 1e9)};
  nanosleep(&ts, nullptr);
  kill(pid, SIGINT);
  int status = 0;
  rusage ru{};
  wait4(pid, &status, 0, &ru);
  const double el = static_cast<double>(monotonic_ns() - t0) * 1e-9;
  const long n = sim.requests_to(kAddress) - before;
  f.per_s = static_cast<double>(n) / el;
  const double cpu_us = (static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) * 1e6 +
                         static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec));
  f.cpu_us_per_reading = cpu_us / static_cast<double>(std::max(n, 1L));
  return f;
}

}  // namespace

int main(int argc, char** argv) {
  spdlog::set_level(spdlog::level::err);  // the pty RS-485 warning is expected here
  const double seconds = argc > 1 ? std::atof(argv[1]) : 3.0;
  const double turnaround_ms = argc > 2 ? std::atof(argv[2]) : 5.0;
  fmt::print(
      "# one plumbsim bus, WitMotion preset, read {} registers (reply {} bytes), 8N1, "
      "byte timing, turnaround {} ms, {} s per run\n",
      kCount, 5 + 2 * kCount, turnaround_ms, seconds);
  fmt::print("{:>7} {:>9} | {:>22} | {:>22} | {:>22} | {:>7}\n", "baud", "limit/s",
             "plumb /s (frac) cpu_us", "minimal /s (frac) cpu", "mbpoll /s (frac) cpu",
             "plumb/min");
  for (int baud : {9600, 115200}) {
    plumb::sim::BusSpec spec;
    spec.name = "bench";
    spec.baud = baud;
    spec.byte_timing = true;
    spec.turnaround_ms = turnaround_ms;
    plumb::sim::SensorSpec s;
    s.id = "wit";
    s.preset = "witmotion-wt901c-485";
    s.address = kAddress;
    spec.sensors.push_back(s);
    auto sim = plumb::sim::SimBus::create(spec, 1).value();
    sim->start();
    const std::string dev = sim->path();
    // Physical limit (docs/devices.md §1): request 8 + reply 5+2N characters, two 3.5-character
    // silences, plus the turnaround; 8N1 is 10 bits a character.
    const double char_s = 10.0 / baud;
    const double limit = 1.0 / ((8 + 3.5 + 5 + 2 * kCount + 3.5) * char_s + turnaround_ms * 1e-3);
    // Two rounds, alternating order, keep each loop's better round (the host is shared).
    Figure p{}, m{}, b{};
    for (int round = 0; round < 2; ++round) {
      Figure p1{}, m1{};
      if (round == 0) {
        p1 = run_plumb(dev, baud, seconds);
        m1 = run_minimal(dev, baud, seconds);
      } else {
        m1 = run_minimal(dev, baud, seconds);
        p1 = run_plumb(dev, baud, seconds);
      }
      if (p1.per_s > p.per_s) p = p1;
      if (m1.per_s > m.per_s) m = m1;
    }
    b = run_mbpoll(*sim, dev, baud, seconds);
    sim->stop();
    fmt::print(
        "{:>7} {:>9.1f} | {:>7.1f} ({:.3f}) {:>6.1f} | {:>7.1f} ({:.3f}) {:>6.1f} | {:>7.1f} "
        "({:.3f}) {:>6.1f} | {:>7.3f}\n",
        baud, limit, p.per_s, p.per_s / limit, p.cpu_us_per_reading, m.per_s, m.per_s / limit,
        m.cpu_us_per_reading, b.per_s, b.per_s / limit, b.cpu_us_per_reading, p.per_s / m.per_s);
    if (p.errors + m.errors > 0)
      fmt::print("#   errors: plumb {} minimal {}\n", p.errors, m.errors);
  }
  return 0;
}
