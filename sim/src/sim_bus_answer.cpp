// SPDX-License-Identifier: Apache-2.0
// The simulated device's side of an exchange: the fault to inject, the reply for the
// request (Modbus or BCD), what the fault does to it, and when it goes back on the line
// (sim_bus.hpp).
#include <spdlog/spdlog.h>

#include <algorithm>
#include <random>

#include "plumb/sim/sim_bus.hpp"
#include "plumb/time.hpp"

namespace plumb::sim {

FaultKind SimBus::pick_fault(Sensor& s, double t_s) {
  {
    std::lock_guard lock(mu_);
    if (s.manual_left > 0) {
      --s.manual_left;
      return s.manual_kind;
    }
  }
  for (const auto& f : s.spec.faults) {
    if (f.start_request >= 0) {
      if (s.requests >= f.start_request && s.requests < f.start_request + f.count) return f.kind;
    } else if (t_s >= f.start_s && t_s < f.start_s + f.duration_s) {
      return f.kind;
    }
  }
  const auto& rf = s.spec.random_faults;
  if (rf.probability > 0 && !rf.kinds.empty()) {
    std::uniform_real_distribution<double> u(0.0, 1.0);
    if (u(bus_rng_) < rf.probability) {
      std::uniform_int_distribution<std::size_t> k(0, rf.kinds.size() - 1);
      return rf.kinds[k(bus_rng_)];
    }
  }
  return FaultKind::none;
}

void SimBus::answer(Sensor& s, std::size_t request_bytes, std::uint8_t cmd, std::uint16_t start,
                    std::uint16_t count, bool config_command, MonoTime rx) {
  const std::int64_t utc = utc_ns();
  const std::int64_t rx_mono_ns = to_mono_ns(rx);
  const double t_s = std::chrono::duration<double>(rx - start_mono_).count();
  const FaultKind fault = pick_fault(s, t_s);
  Exchange ex;
  ex.utc_ns = utc;
  ex.mono_ns = rx_mono_ns;
  ex.bus = spec_.name;
  ex.sensor_id = s.spec.id;
  ex.address = s.address;
  ex.fault = fault;
  ex.config_command = config_command;
  ex.truth = truth_of(s, utc, rx_mono_ns, t_s);
  const double sigma = s.spec.noise_deg.value_or(s.profile.noise_class_deg);
  std::normal_distribution<double> noise(0.0, sigma > 0 ? sigma : 1e-300);
  DeviceValues v{ex.truth.device_x_deg + (sigma > 0 ? noise(s.rng) : 0.0),
                 ex.truth.device_y_deg + (sigma > 0 ? noise(s.rng) : 0.0), ex.truth.temperature_c};
  {
    std::lock_guard lock(mu_);  // set_jingyan_setup changes them from another thread
    v.jingyan_mode = s.spec.jingyan_mode;
    v.jingyan_unit = s.spec.jingyan_unit;
  }
  if (fault == FaultKind::stuck_value) {
    if (!s.stuck) s.stuck_values = v;
    s.stuck = true;
    v = s.stuck_values;
  } else {
    s.stuck = false;
  }
  ex.reported = v;
  if (config_command)
    spdlog::warn("plumbsim {}: {} got configuration command {:#04x}", spec_.name, s.spec.id, cmd);

  std::vector<std::uint8_t> reply;
  const auto addr8 = static_cast<std::uint8_t>(s.address);
  if (s.profile.family == Family::modbus) {
    if (cmd == 0x06) {
      // Write single register: echo (MB App Protocol §6.6); the value is not kept.
      reply = {addr8,
               cmd,
               static_cast<std::uint8_t>(start >> 8),
               static_cast<std::uint8_t>(start),
               static_cast<std::uint8_t>(count >> 8),
               static_cast<std::uint8_t>(count)};
      sim_append_crc(reply);
    } else {
      reply = modbus_reply(s.spec, addr8, cmd, start, count, v);
    }
  } else {
    reply = bcd_reply(s.profile, static_cast<std::uint32_t>(s.address), cmd, v);
  }

  // Faults (ex.fault) change what goes back.
  double extra_ms = 0.0;
  switch (fault) {
    case FaultKind::no_reply:
      reply.clear();
      break;
    case FaultKind::late_reply:
      extra_ms = s.spec.late_ms;
      break;
    case FaultKind::crc_error:
      reply.back() = static_cast<std::uint8_t>(reply.back() ^ 0x5A);
      break;
    case FaultKind::truncated:
      reply.resize(std::max<std::size_t>(1, reply.size() / 2));
      break;
    case FaultKind::garbage: {
      std::uniform_int_distribution<int> b(0, 255);
      for (auto& byte : reply) byte = static_cast<std::uint8_t>(b(bus_rng_));
      break;
    }
    case FaultKind::wrong_address: {
      if (s.profile.family == Family::modbus) {
        reply.resize(reply.size() - 2);
        reply[0] = static_cast<std::uint8_t>(reply[0] + 1);
        sim_append_crc(reply);
      } else {
        reply[2 + s.profile.address_width - 1] =
            static_cast<std::uint8_t>(reply[2 + s.profile.address_width - 1] + 1);
        reply.back() = sim_sum8(std::span(reply).subspan(1, reply.size() - 2));
      }
      break;
    }
    case FaultKind::disconnect: {
      reply.clear();
      std::lock_guard lock(mu_);
      pending_disconnect_ms_ = s.spec.disconnect_ms;
      break;
    }
    case FaultKind::stuck_value:
    case FaultKind::none:
      break;
  }
  ex.replied = !reply.empty();
  {
    std::lock_guard lock(mu_);
    ++s.requests;
    if (config_command) ++config_commands_;
    if (log_.size() >= 10000) log_.erase(log_.begin(), log_.begin() + 1000);
    log_.push_back(ex);
  }
  if (on_exchange_) on_exchange_(ex);
  if (reply.empty()) return;

  // Timing. Without byte timing the reply leaves after the turnaround. With it the line is
  // modelled: the request occupies request_bytes characters, then 3.5 characters of silence
  // (Serial Line §2.5.1.1), the device turnaround, the reply's characters, and 3.5 more
  // before the line is free - the physical limit of docs/devices.md §1 at zero turnaround.
  const double turnaround_ms = s.spec.turnaround_ms.value_or(spec_.turnaround_ms);
  const Nanos turnaround(static_cast<std::int64_t>(turnaround_ms * 1e6 + extra_ms * 1e6));
  MonoTime due = rx + turnaround;
  if (spec_.byte_timing) {
    const Nanos c = char_time();
    const MonoTime begin = std::max(rx, wire_free_);
    const Nanos silence = c * 7 / 2;
    due = begin + static_cast<std::int64_t>(request_bytes) * c + silence + turnaround +
          static_cast<std::int64_t>(reply.size()) * c;
    wire_free_ = due + silence;
  }
  send(std::move(reply), due);
}

}  // namespace plumb::sim
