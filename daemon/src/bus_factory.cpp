// SPDX-License-Identifier: Apache-2.0
// One configured bus -> driver bus, GPIO lines, poller (bus_factory.hpp).
#include "plumb/daemon/bus_factory.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>

#include "plumb/drivers/can_bus.hpp"

namespace plumb::daemon {
namespace {

// CANopen set-up of a node on its first poll (drivers/can_bus.hpp): the SDO upload of 0x6000
// and the downloads of 0x1800 sub 2 and sub 5, each bounded by sdo_timeout_ms.
constexpr std::int64_t kCanopenSetupSdos = 3;

Result<std::unique_ptr<drivers::OutputLine>> open_line(const GpioLineOpener& opener,
                                                       const config::Bus& bus, const char* key,
                                                       unsigned offset, bool active_low,
                                                       bool initial_active) {
  drivers::GpioLineConfig c;
  c.chip = bus.gpio.chip;
  c.offset = offset;
  c.active_low = active_low;
  c.initial_active = initial_active;
  c.consumer = "plumbd";
  c.name = fmt::format("{}:{}", bus.name, key);
  auto line = opener(c);
  if (!line) {
    return fail(line.error().code == drivers::DriverErrc::port_unavailable ? Errc::not_found
                                                                           : Errc::io_error,
                fmt::format("bus {}: GPIO {} (chip '{}', line {}): {}", bus.name, key,
                            bus.gpio.chip, offset, line.error().message));
  }
  return std::move(*line);
}

}  // namespace

GpioLineOpener libgpiod_line_opener() {
  return [](const drivers::GpioLineConfig& c) { return drivers::open_gpio_line(c); };
}

std::int64_t transaction_deadline_ms(const config::Config& cfg, const config::Bus& bus) {
  if (config::is_can_protocol(bus.protocol)) {
    std::int64_t ms = bus.options.response_timeout_ms;
    if (bus.protocol == drivers::kProtocolCanopen) ms += kCanopenSetupSdos * bus.can.sdo_timeout_ms;
    return ms;
  }
  // One transaction's frames, when the bus has a sensor at all (the same for each of them).
  const bool has_sensor = std::any_of(cfg.sensors.begin(), cfg.sensors.end(),
                                      [&](const config::Sensor& s) { return s.bus == bus.name; });
  const double frame_ms = has_sensor ? config::estimated_transaction_ms(bus) : 0.0;
  return bus.options.response_timeout_ms + bus.options.byte_timeout_ms +
         static_cast<std::int64_t>(frame_ms);
}

Result<BusWiring> wire_bus(const config::Config& cfg, const config::Bus& bus,
                           const GpioLineOpener& opener, Clock* clock, Wakeup* output_ready) {
  BusWiring w;
  drivers::OutputLine* de_re = nullptr;
  drivers::OutputLine* power = nullptr;
  if (!bus.gpio.chip.empty()) {
    if (bus.gpio.de_re_line) {
      // Requested inactive: the transceiver listens until a request is sent.
      auto l = open_line(opener, bus, "de_re_line", *bus.gpio.de_re_line, false, false);
      if (!l) return unexpected(std::move(l).error());
      de_re = l->get();
      w.lines.push_back(std::move(*l));
    }
    if (bus.gpio.power_line) {
      // Requested active: the sensors are powered from the start.
      auto l = open_line(opener, bus, "power_line", *bus.gpio.power_line, bus.gpio.power_active_low,
                         true);
      if (!l) return unexpected(std::move(l).error());
      power = l->get();
      w.lines.push_back(std::move(*l));
    }
  }

  std::unique_ptr<drivers::Bus> b;
  if (config::is_can_protocol(bus.protocol)) {
    auto made = drivers::make_can_bus(bus.can);
    if (!made) {
      return fail(Errc::invalid_argument,
                  fmt::format("bus {}: {}", bus.name, made.error().message));
    }
    b = std::move(*made);
    w.description = fmt::format("{} on {}", bus.protocol, bus.can.interface);
  } else {
    drivers::BusOptions options = bus.options;
    // libmodbus's custom-RTS hook (Modbus) or the BCD bus calls it around every request.
    if (de_re != nullptr) options.direction = drivers::direction_hook(*de_re);
    auto made = drivers::make_bus(options);
    if (!made) {
      return fail(Errc::invalid_argument,
                  fmt::format("bus {}: {}", bus.name, made.error().message));
    }
    b = std::move(*made);
    w.description = fmt::format("{} on {} at {} baud", bus.protocol, bus.options.serial.device,
                                bus.options.serial.baud);
  }
  if (de_re != nullptr) w.description += fmt::format(", DE/RE {}", de_re->name());

  poller::PollerOptions po;
  po.name = bus.name;
  po.transaction_deadline_ms = transaction_deadline_ms(cfg, bus);
  po.clock = clock;
  po.output_ready = output_ready;
  if (power != nullptr) {
    poller::PowerSwitchPlan sw;
    sw.line = power;
    sw.cycle_after_failures = bus.gpio.power_cycle_after;
    sw.off_ms = bus.gpio.power_off_ms;
    sw.settle_ms = bus.gpio.power_settle_ms;
    sw.min_interval_ms = bus.gpio.power_min_interval_ms;
    po.power_switches.push_back(sw);
    w.description += fmt::format(", power switch {} (cycled after {} failures)", power->name(),
                                 sw.cycle_after_failures);
  }

  std::vector<poller::SensorPlan> plans;
  for (const auto& s : cfg.sensors) {
    if (s.bus != bus.name) continue;
    auto index = b->add_sensor(s.driver);
    if (!index) {
      return fail(Errc::invalid_argument,
                  fmt::format("bus {}: sensor {}: {}", bus.name, s.id, index.error().message));
    }
    poller::SensorPlan p;
    p.bus_index = *index;
    p.interval_ms = s.poll_interval_ms;
    p.limits.min_deg = -s.range_deg;
    p.limits.max_deg = s.range_deg;
    p.limits.max_step_deg = s.max_step_deg;
    if (power != nullptr) p.power_switch = 0;
    plans.push_back(p);
  }
  auto p = poller::BusPoller::create(std::move(b), po, std::move(plans));
  if (!p) {
    return fail(Errc::invalid_argument, fmt::format("bus {}: {}", bus.name, p.error().message));
  }
  w.poller = std::move(*p);
  return w;
}

}  // namespace plumb::daemon
