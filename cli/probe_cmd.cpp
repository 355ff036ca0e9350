// SPDX-License-Identifier: Apache-2.0
// plumbctl probe: commissioning check that a sensor answers, using the daemon's own drivers.
//
//   plumbctl probe --driver NAME --device PATH [--baud N] [--parity N|E|O] [--address A]
//                  [--count K] [--json] [--timeout-ms MS] [--interval-ms MS] [--option K=V ...]
//   plumbctl probe --can IFACE --driver cia410|j1939-ssi|j1939-ssi2 --node N [--count K] ...
//                  (IFACE: a SocketCAN interface such as can0, or unix:PATH for plumbsim)
//   plumbctl probe --sensor ID [--config FILE] [--count K] [--json]
//                  (everything from plumbd's configuration; also the mapped X/Y and the
//                  corrected tilt xt/yt, as plumbd computes them: probe_sensor.hpp)
//
// Reads K times and prints each reading (device axes, docs/conventions.md §7 x_deg/y_deg) or
// the typed error. It only ever sends read requests, and it takes the same port lock as the
// daemon, so it refuses a port another process holds. On CAN it reads 0x6000 by SDO, sends
// NMT start and SYNC (CiA 410 via plumb::drivers' CAN bus) and never writes configuration.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <ctime>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "commands.hpp"
#include "plumb/drivers/can_bus.hpp"
#include "plumb/drivers/driver.hpp"
#include "plumb/time.hpp"
#include "plumb/time_text.hpp"
#include "probe_sensor.hpp"

namespace plumbctl {
namespace {

namespace pd = plumb::drivers;

struct ProbeArgs {
  std::string driver;
  std::string device;
  std::string can;  // CAN interface instead of a serial device
  int node = -1;    // CANopen node id / J1939 source address (same as --address)
  int baud = 9600;
  std::string parity = "N";
  int data_bits = 8;
  int stop_bits = 1;
  int address = -1;
  int count = 1;
  bool json = false;
  std::int64_t timeout_ms = 500;
  std::int64_t interval_ms = 200;
  std::vector<std::string> options;
  std::string sensor;  // --sensor: everything from the configuration
  std::string config;  // --config (default $PLUMB_CONFIG or /etc/plumb/plumbd.toml)
};

std::string iso_utc(std::int64_t utc_ns) { return plumb::format_rfc3339_utc_ms(utc_ns); }

int exit_for(pd::DriverErrc c) {
  switch (c) {
    case pd::DriverErrc::invalid_config:
      return kExitUsage;
    default:  // port busy or unavailable, timeouts, bad frames: the device cannot be read
      return kExitUnavailable;
  }
}

int read_loop(const ProbeArgs& a, pd::Bus& b, int address, const ProbeSensor* configured);

void print_error(const ProbeArgs& a, int n, const pd::DriverError& e) {
  if (a.json) {
    nlohmann::json j{{"n", n}, {"status", pd::to_string(e.code)}, {"error", e.message}};
    if (e.code == pd::DriverErrc::modbus_exception) j["modbus_exception"] = e.modbus_exception;
    std::cout << j.dump() << std::endl;
  } else {
    std::cout << fmt::format("{:3}  {}: {}", n, pd::to_string(e.code), e.message) << std::endl;
  }
}

pd::DriverResult<std::unique_ptr<pd::Bus>> make_can_probe_bus(const ProbeArgs& a) {
  auto proto = pd::can_protocol_of(a.driver);
  if (!proto) return plumb::unexpected(proto.error());
  pd::CanBusOptions co;
  co.protocol = *proto;
  co.interface = a.can;
  co.sdo_timeout_ms = a.timeout_ms;
  co.configure_tpdo = false;  // a probe reads; it never rewrites the node's PDO set-up
  return pd::make_can_bus(co);
}

// probe --sensor ID: the configured bus, driver, address and options; mapped and corrected.
int run_probe_sensor(const ProbeArgs& a) {
  if (!a.device.empty() || !a.can.empty() || !a.driver.empty()) {
    spdlog::error(
        "--sensor takes the bus and driver from the configuration: drop --device, "
        "--can and --driver");
    return kExitUsage;
  }
  const std::string path = a.config.empty() ? default_config_path() : a.config;
  auto ps = probe_sensor_from_config(path, a.sensor);
  if (!ps) {
    std::istringstream lines(ps.error().message);  // every problem of the file, one a line
    for (std::string line; std::getline(lines, line);) spdlog::error("{}", line);
    return ps.error().code == plumb::Errc::not_found ? kExitUsage : kExitInput;
  }
  if (!a.json) std::cout << ps->describe << std::endl;
  auto bus = ps->can ? pd::make_can_bus(ps->can_bus) : pd::make_bus(ps->bus);
  if (!bus) {
    spdlog::error("{}", bus.error().message);
    return kExitUsage;
  }
  ProbeArgs run = a;
  run.driver = ps->sensor.driver;
  for (const auto& [k, v] : ps->sensor.options) run.options.push_back(fmt::format("{}={}", k, v));
  return read_loop(run, *bus.value(), ps->sensor.address, &*ps);
}

int run_probe(const ProbeArgs& a) {
  if (!a.sensor.empty()) return run_probe_sensor(a);
  if (a.driver.empty()) {
    spdlog::error("give --driver (with --device or --can), or --sensor ID");
    return kExitUsage;
  }
  if (a.device.empty() == a.can.empty()) {
    spdlog::error("give exactly one of --device (serial) or --can (CAN interface)");
    return kExitUsage;
  }
  if (!a.can.empty()) {
    auto bus = make_can_probe_bus(a);
    if (!bus) {
      spdlog::error("{}", bus.error().message);
      return kExitUsage;
    }
    return read_loop(a, *bus.value(), a.node >= 0 ? a.node : a.address, nullptr);
  }
  auto proto = pd::protocol_of(a.driver);
  if (!proto) {
    spdlog::error("{}", proto.error().message);
    return kExitUsage;
  }
  pd::BusOptions bo;
  bo.protocol = *proto;
  bo.serial = {a.device, a.baud, a.parity.empty() ? 'N' : a.parity[0], a.data_bits, a.stop_bits};
  bo.response_timeout_ms = a.timeout_ms;
  bo.byte_timeout_ms = std::min<std::int64_t>(a.timeout_ms, 100);
  auto bus = pd::make_bus(bo);
  if (!bus) {
    spdlog::error("{}", bus.error().message);
    return kExitUsage;
  }
  return read_loop(a, *bus.value(), a.address, nullptr);
}

int read_loop(const ProbeArgs& a, pd::Bus& b, int address, const ProbeSensor* configured) {
  pd::SensorOptions so;
  so.id = "probe";
  so.driver = a.driver;
  so.address = address;
  for (const auto& kv : a.options) {
    const auto eq = kv.find('=');
    if (eq == std::string::npos || eq == 0) {
      spdlog::error("--option '{}' is not KEY=VALUE", kv);
      return kExitUsage;
    }
    so.options[kv.substr(0, eq)] = kv.substr(eq + 1);
  }
  if (auto idx = b.add_sensor(so); !idx) {
    spdlog::error("{}", idx.error().message);
    return kExitUsage;
  }
  if (auto o = b.open(); !o) {
    spdlog::error("{}", o.error().message);
    return exit_for(o.error().code);
  }
  int good = 0;
  for (int n = 1; n <= a.count; ++n) {
    const plumb::MonoTime start = plumb::mono_now();
    // The deadline leaves room for the byte timeout after the response timeout.
    auto r = b.poll(0, start + plumb::Millis(a.timeout_ms + 200));
    if (r) {
      ++good;
      if (a.json) {
        nlohmann::json j{{"n", n},
                         {"status", "ok"},
                         {"utc", iso_utc(r->time.utc_ns)},
                         {"x_deg", r->x_deg},
                         {"y_deg", r->y_deg},
                         {"quality", r->quality}};
        j["temperature_c"] =
            r->temperature_c ? nlohmann::json(*r->temperature_c) : nlohmann::json();
        if (!r->temperature_c) j.erase("temperature_c");
        if (configured != nullptr) {
          const auto t = configured->plan->apply(r->x_deg, r->y_deg, r->temperature_c);
          j["X_deg"] = t.sx_deg;
          j["Y_deg"] = t.sy_deg;
          j["xt_deg"] = t.xt_deg;
          j["yt_deg"] = t.yt_deg;
          j["calibration_id"] = configured->calibration_id;
          j["bracket_offset_known"] = t.bracket_offset_known;
        }
        std::cout << j.dump() << std::endl;
      } else {
        std::string t =
            r->temperature_c ? fmt::format("  temperature_c {:+.3f}", *r->temperature_c) : "";
        if (configured != nullptr) {
          const auto tt = configured->plan->apply(r->x_deg, r->y_deg, r->temperature_c);
          t += fmt::format("  X_deg {:+.4f}  Y_deg {:+.4f}  xt_deg {:+.4f}  yt_deg {:+.4f}",
                           tt.sx_deg, tt.sy_deg, tt.xt_deg, tt.yt_deg);
        }
        std::cout << fmt::format("{:3}  ok  {}  x_deg {:+.4f}  y_deg {:+.4f}{}", n,
                                 iso_utc(r->time.utc_ns), r->x_deg, r->y_deg, t)
                  << std::endl;
      }
    } else {
      print_error(a, n, r.error());
      if (r.error().code == pd::DriverErrc::port_busy) return kExitUnavailable;
    }
    if (n < a.count) {
      const plumb::MonoTime next = start + plumb::Millis(a.interval_ms);
      const std::int64_t left_ns = (next - plumb::mono_now()).count();
      if (left_ns > 0) {
        timespec ts{static_cast<time_t>(left_ns / plumb::kNsPerS),
                    static_cast<long>(left_ns % plumb::kNsPerS)};
        nanosleep(&ts, nullptr);
      }
    }
  }
  if (good == a.count) return kExitOk;
  return good == 0 ? kExitUnavailable : kExitCompute;
}

}  // namespace

void register_probe(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<ProbeArgs>();
  std::string names;
  std::vector<std::string> all = pd::driver_names();
  for (auto n : {pd::kDriverCia410, pd::kDriverJ1939Ssi, pd::kDriverJ1939Ssi2}) all.emplace_back(n);
  for (const auto& n : all) names += (names.empty() ? "" : ", ") + n;
  auto* cmd = app.add_subcommand(
      "probe",
      "read a sensor K times with the daemon's driver (commissioning check)\n"
      "  e.g. plumbctl probe --driver jingyan-tll90s --device /dev/ttyUSB0 --address 1 --count 5");
  cmd->add_option("--driver", args->driver, "driver name: " + names)->check(CLI::IsMember(all));
  cmd->add_option("--sensor", args->sensor,
                  "a configured sensor: bus, driver, address and options from the configuration; "
                  "also prints the mapped X/Y and the corrected tilt xt/yt");
  cmd->add_option("--config", args->config,
                  "plumbd's configuration for --sensor (default $PLUMB_CONFIG or "
                  "/etc/plumb/plumbd.toml)");
  cmd->add_option("--device", args->device, "serial port, e.g. /dev/ttyUSB0");
  cmd->add_option("--can", args->can, "CAN interface (can0) or unix:PATH (plumbsim)");
  cmd->add_option("--node", args->node, "CANopen node id 1..127 / J1939 source address");
  cmd->add_option("--baud", args->baud, "baud rate")->capture_default_str();
  cmd->add_option("--parity", args->parity, "N, E or O")
      ->check(CLI::IsMember({"N", "E", "O"}))
      ->capture_default_str();
  cmd->add_option("--data-bits", args->data_bits, "data bits")->capture_default_str();
  cmd->add_option("--stop-bits", args->stop_bits, "stop bits")->capture_default_str();
  cmd->add_option("--address", args->address, "slave address (default: the preset's)");
  cmd->add_option("--count", args->count, "number of reads")
      ->check(CLI::Range(1, 1000000))
      ->capture_default_str();
  cmd->add_option("--timeout-ms", args->timeout_ms, "response timeout")
      ->check(CLI::Range(1, 60000))
      ->capture_default_str();
  cmd->add_option("--interval-ms", args->interval_ms, "time between reads")->capture_default_str();
  cmd->add_option("--option", args->options, "preset override KEY=VALUE (repeatable)");
  cmd->add_flag("--json", args->json,
                "one JSON object per line: x_deg, y_deg, temperature_c, status");
  cmd->footer(
      "Exit status: 0 every read answered, 4 some failed, 5 none answered or the port is "
      "missing or held by another process, 2 bad arguments or unknown --sensor, 3 invalid "
      "configuration. Commissioning with --sensor: raise the +x end of the platform; X_deg "
      "must grow (docs/conventions.md §4).");
  cmd->callback([args, exit_code] { *exit_code = run_probe(*args); });
}

}  // namespace plumbctl
