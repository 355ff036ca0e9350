// SPDX-License-Identifier: Apache-2.0
// The daemon's own settings: [uplink] (uplink_config.cpp), [storage], [socket],
// [calibration] and [logging] (docs/config.md).
#include <fmt/format.h>

#include <cstdlib>
#include <string>
#include <string_view>

#include "readers.hpp"
#include "uplink_config.hpp"

namespace plumb::config::detail {

void read_sections(TableReader& root, Config& c, Problems& problems) {
  if (const toml::node* n = root.get("uplink")) {
    read_uplink(*n, c.tower.id, c.uplink,
                [&](int line, std::string_view key, std::string_view what) {
                  problems.add(line, key, what);
                });
  }
  if (const toml::node* n = root.get("storage")) {
    if (const auto* t = n->as_table()) {
      TableReader r(*t, "storage", problems);
      r.string("path", c.storage.path);
      r.integer("raw_retention_days", c.storage.raw_retention_days, 1, 36'500);
      r.integer("max_size_mb", c.storage.max_size_mb, 1, 1'000'000);
      r.integer("batch_max_samples", c.storage.batch_max_samples, 1, 100'000);
      r.integer("batch_max_ms", c.storage.batch_max_ms, 0, 60'000);
      r.integer("durability_window_s", c.storage.durability_window_s, 1, 300);
      r.number("card_endurance_tbw", c.storage.card_endurance_tbw, 0.0, 1e6);
      // The power-fail input: the line's asserting edge, electrical (a supervisor's PFO
      // output is active-low: falling). Line and edge mean nothing without the chip; an
      // empty chip ("${PLUMB_PF_CHIP:-}") is no input.
      r.string("power_fail_chip", c.storage.power_fail_chip);
      static constexpr std::string_view kEdges[] = {"falling", "rising"};
      std::string edge = "falling";
      r.choice("power_fail_edge", edge, kEdges);
      c.storage.power_fail_rising = edge == "rising";
      if (c.storage.power_fail_chip.empty()) {
        for (std::string_view k : {"power_fail_line", "power_fail_edge"}) {
          if (r.has(k)) {
            (void)r.get(k);
            problems.add(line_of(*t->get(k)), r.key_path(k), "needs power_fail_chip");
          }
        }
      } else {
        c.storage.power_fail_key_line = line_of(*t->get("power_fail_chip"));
        r.integer("power_fail_line", c.storage.power_fail_line, 0, 1023, true);
      }
      r.finish();
    }
  }
  if (const toml::node* n = root.get("socket")) {
    if (const auto* t = n->as_table()) {
      TableReader r(*t, "socket", problems);
      r.string("path", c.socket.path);
      r.string("read_group", c.socket.read_group);
      r.string("admin_group", c.socket.admin_group);
      std::string mode;
      r.string("mode", mode);
      if (!mode.empty()) {
        char* end = nullptr;
        const unsigned long m = std::strtoul(mode.c_str(), &end, 8);
        if (*end != '\0' || m > 0777) {
          problems.add(line_of(*t->get("mode")), "socket.mode",
                       fmt::format("expected an octal mode such as \"0660\", got '{}'", mode));
        } else {
          c.socket.mode = static_cast<unsigned>(m);
        }
      }
      r.integer("max_clients", c.socket.max_clients, 1, 1024);
      r.integer("reserved_admin_clients", c.socket.reserved_admin_clients, 0, 1023);
      r.integer("max_clients_per_uid", c.socket.max_clients_per_uid, 1, 1024);
      r.integer("idle_timeout_s", c.socket.idle_timeout_s, 0, 86'400);
      if (c.socket.reserved_admin_clients >= c.socket.max_clients) {
        const toml::node* k = t->get("reserved_admin_clients");
        problems.add(k ? line_of(*k) : line_of(*t), "socket.reserved_admin_clients",
                     fmt::format("{} reserved of {} max_clients leaves none for the read group; "
                                 "expected fewer than max_clients",
                                 c.socket.reserved_admin_clients, c.socket.max_clients));
      }
      r.finish();
    }
  }
  if (const toml::node* n = root.get("calibration")) {
    if (const auto* t = n->as_table()) {
      TableReader r(*t, "calibration", problems);
      r.number("settled_window_s", c.calibration.settled_window_s, 1.0, 3600.0);
      r.number("sensor_noise_deg", c.calibration.sensor_noise_deg, 1e-5, 1.0);
      r.number("max_sigma_deg", c.calibration.max_sigma_deg, 1e-4, 1.0);
      r.finish();
    }
  }
  if (const toml::node* n = root.get("logging")) {
    if (const auto* t = n->as_table()) {
      TableReader r(*t, "logging", problems);
      static constexpr std::string_view kLevels[] = {"trace", "debug", "info", "warning", "error"};
      r.choice("level", c.logging.level, kLevels);
      r.integer("repeat_suppress_s", c.logging.repeat_suppress_s, 0, 86'400);
      r.finish();
    }
  }
}

}  // namespace plumb::config::detail
