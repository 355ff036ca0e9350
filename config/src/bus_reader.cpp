// SPDX-License-Identifier: Apache-2.0
// One [[bus]] table: its protocol (the drivers' protocol table), the serial line or CAN
// interface settings, and the optional [bus.gpio] DE/RE and power lines (docs/config.md).
#include <fmt/format.h>

#include <string>
#include <string_view>

#include "plumb/drivers/registry.hpp"
#include "readers.hpp"

namespace plumb::config::detail {

void read_bus(TableReader& r, Config& c, Problems& problems) {
  Bus b;
  locate(r, b);
  r.string("name", b.name, true);
  r.choice("protocol", b.protocol, drivers::all_protocol_names(), true);
  b.options.protocol = b.protocol;
  if (is_can_protocol(b.protocol)) {
    // drivers/can_bus.hpp: "can0" opens CAN_RAW, "unix:PATH" a simulated segment (plumbsim).
    b.can.protocol = b.protocol;
    r.string("interface", b.can.interface, true);
    r.integer("response_timeout_ms", b.options.response_timeout_ms, 10, 10'000);
    if (b.protocol == "canopen") {
      std::string trigger = "sync";
      static constexpr std::string_view kTriggers[] = {"sync", "event_timer"};
      r.choice("tpdo_trigger", trigger, kTriggers);
      b.can.trigger =
          trigger == "event_timer" ? drivers::TpdoTrigger::event_timer : drivers::TpdoTrigger::sync;
      // 0x1800 sub 5 is a u16 in ms (CiA 301 §7.5.2.35).
      r.integer("event_timer_ms", b.can.event_timer_ms, 1, 0xFFFF);
      r.boolean("configure_tpdo", b.can.configure_tpdo);
      r.integer("sdo_timeout_ms", b.can.sdo_timeout_ms, 1, 10'000);
      r.integer("heartbeat_timeout_ms", b.can.heartbeat_timeout_ms, 0, 600'000);
    }
  } else {
    auto& s = b.options.serial;
    r.string("device", s.device, !b.protocol.empty());
    r.integer("baud", s.baud, 1200, 4'000'000);
    std::string parity(1, s.parity);
    static constexpr std::string_view kParity[] = {"N", "E", "O"};
    r.choice("parity", parity, kParity);
    s.parity = parity.empty() ? 'N' : parity[0];
    r.integer("data_bits", s.data_bits, 7, 8);
    r.integer("stop_bits", s.stop_bits, 1, 2);
    r.integer("response_timeout_ms", b.options.response_timeout_ms, 10, 10'000);
    r.integer("byte_timeout_ms", b.options.byte_timeout_ms, 1, 10'000);
    r.integer("inter_request_pause_ms", b.options.inter_request_pause_ms, 0, 10'000);
    r.integer("turnaround_ms", b.turnaround_ms, 0, 10'000);
    r.boolean("rs485_mode", b.options.rs485_mode);
  }
  if (const toml::node* g = r.get("gpio")) {
    if (const auto* gt = g->as_table()) {
      TableReader gr(*gt, r.key_path("gpio"), problems);
      gr.string("chip", b.gpio.chip, true);
      unsigned line = 0;
      if (gr.has("de_re_line")) {
        gr.integer("de_re_line", line, 0, 1023);
        b.gpio.de_re_line = line;
      }
      if (gr.has("power_line")) {
        gr.integer("power_line", line, 0, 1023);
        b.gpio.power_line = line;
      }
      gr.boolean("power_active_low", b.gpio.power_active_low);
      static constexpr std::string_view kPowerKeys[] = {"power_cycle_after", "power_off_ms",
                                                        "power_settle_ms", "power_min_interval_ms"};
      gr.integer("power_cycle_after", b.gpio.power_cycle_after, 1, 1000);
      gr.integer("power_off_ms", b.gpio.power_off_ms, 1, 3'600'000);
      gr.integer("power_settle_ms", b.gpio.power_settle_ms, 0, 3'600'000);
      gr.integer("power_min_interval_ms", b.gpio.power_min_interval_ms, 0, 86'400'000);
      if (!b.gpio.power_line) {
        for (auto k : kPowerKeys) {
          if (gr.has(k)) {
            problems.add(line_of(*gt->get(k)), gr.key_path(k), "needs power_line on this bus");
          }
        }
      }
      if (b.gpio.de_re_line && is_can_protocol(b.protocol)) {
        problems.add(
            line_of(*gt->get("de_re_line")), gr.key_path("de_re_line"),
            fmt::format("a CAN bus has no RS-485 direction line (protocol {})", b.protocol));
      }
      gr.finish();
    } else {
      problems.add(line_of(*g), r.key_path("gpio"), "expected a table");
    }
  }
  c.buses.push_back(std::move(b));
}

}  // namespace plumb::config::detail
