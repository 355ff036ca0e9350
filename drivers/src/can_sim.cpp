// SPDX-License-Identifier: Apache-2.0
// CanSensorSim: simulated CiA 410 nodes and J1939 slope sensors on a CAN channel.
#include "plumb/drivers/can_sim.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "plumb/time.hpp"

namespace plumb::drivers {

namespace {
constexpr std::int64_t kNever = std::numeric_limits<std::int64_t>::max();

CanFrame frame(std::uint32_t id, bool ext, std::initializer_list<std::uint8_t> b) {
  CanFrame f;
  f.id = id;
  f.extended = ext;
  f.len = static_cast<std::uint8_t>(b.size());
  std::copy(b.begin(), b.end(), f.data.begin());
  return f;
}

std::uint8_t byte(std::uint32_t v, int k) { return static_cast<std::uint8_t>(v >> (8 * k)); }
}  // namespace

void CanSensorSim::add(const CanopenNode& n) {
  std::lock_guard lock(mu_);
  NodeState s;
  s.cfg = n;
  nodes_.push_back(s);
}

void CanSensorSim::add(const J1939Sensor& s) {
  std::lock_guard lock(mu_);
  j1939_.push_back({s, 0, true});
}

void CanSensorSim::start() {
  if (thread_.joinable()) return;
  stop_ = false;
  thread_ = std::thread([this] { run(); });
}

void CanSensorSim::stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
}

void CanSensorSim::set_slope(std::uint8_t node, double long_deg, double lateral_deg) {
  std::lock_guard lock(mu_);
  for (auto& n : nodes_)
    if (n.cfg.node == node) {
      n.cfg.long_deg = long_deg;
      n.cfg.lateral_deg = lateral_deg;
    }
}

void CanSensorSim::set_pitch_roll(std::uint8_t source, double pitch_deg, double roll_deg) {
  std::lock_guard lock(mu_);
  for (auto& s : j1939_)
    if (s.cfg.source == source) {
      s.cfg.pitch_deg = pitch_deg;
      s.cfg.roll_deg = roll_deg;
    }
}

void CanSensorSim::set_heartbeat(std::uint8_t node, bool on) {
  std::lock_guard lock(mu_);
  for (auto& n : nodes_)
    if (n.cfg.node == node) n.heartbeat_on = on;
}

void CanSensorSim::send_emcy(std::uint8_t node, std::uint16_t code, std::uint8_t reg) {
  std::lock_guard lock(mu_);
  // EMCY 0x080 + node: code (LE), error register, 5 vendor bytes (CiA 301 §7.2.7.3.1).
  send(frame(0x080u + node, false, {byte(code, 0), byte(code, 1), reg, 0, 0, 0, 0, 0}));
}

void CanSensorSim::reboot(std::uint8_t node) {
  std::lock_guard lock(mu_);
  for (auto& n : nodes_)
    if (n.cfg.node == node) {
      n.nmt = 0x7F;
      n.tx_type = 0x01;
      n.event_timer_ms = 0;
      n.boot_pending = true;
    }
}

CanSensorSim::Counters CanSensorSim::counters() const {
  std::lock_guard lock(mu_);
  return counters_;
}

void CanSensorSim::send(const CanFrame& f) {
  (void)ch_.write(f, mono_now() + Millis(50));  // a full socket loses the frame, as a bus would
}

void CanSensorSim::send_tpdo(NodeState& n) {
  // TPDO1 0x180 + node: 0x6010 then 0x6020, i16 little endian in resolution units (docs/devices.md
  // §3).
  const double unit = n.cfg.resolution_mdeg * 0.001;
  const auto x =
      static_cast<std::uint16_t>(static_cast<std::int16_t>(std::lround(n.cfg.long_deg / unit)));
  const auto y =
      static_cast<std::uint16_t>(static_cast<std::int16_t>(std::lround(n.cfg.lateral_deg / unit)));
  send(frame(0x180u + n.cfg.node, false, {byte(x, 0), byte(x, 1), byte(y, 0), byte(y, 1)}));
  ++counters_.tpdos;
}

void CanSensorSim::handle_sdo(NodeState& n, const CanFrame& f) {
  ++counters_.sdo_requests;
  const std::uint8_t cmd = f.data[0];
  const std::uint16_t index = static_cast<std::uint16_t>(f.data[1] | (f.data[2] << 8));
  const std::uint8_t sub = f.data[3];
  const std::uint32_t reply_id = 0x580u + n.cfg.node;
  const auto reply = [&](std::uint8_t c, std::uint32_t v) {
    send(frame(reply_id, false,
               {c, f.data[1], f.data[2], sub, byte(v, 0), byte(v, 1), byte(v, 2), byte(v, 3)}));
  };
  const auto abort = [&](std::uint32_t code) { reply(0x80, code); };  // CiA 301 §7.2.4.3.17
  const double unit = n.cfg.resolution_mdeg * 0.001;
  if (cmd == 0x40) {  // upload request
    if (index == 0x6000 && sub == 0) return reply(0x4B, n.cfg.resolution_mdeg);
    if (index == 0x6010 && sub == 0)
      return reply(0x4B, static_cast<std::uint16_t>(
                             static_cast<std::int16_t>(std::lround(n.cfg.long_deg / unit))));
    if (index == 0x6020 && sub == 0)
      return reply(0x4B, static_cast<std::uint16_t>(
                             static_cast<std::int16_t>(std::lround(n.cfg.lateral_deg / unit))));
    if (index == 0x1800 && sub == 2) return reply(0x4F, n.tx_type);
    if (index == 0x1800 && sub == 5) return reply(0x4B, n.event_timer_ms);
    return abort(0x06020000);
  }
  if (cmd == 0x2F || cmd == 0x2B || cmd == 0x23) {  // expedited download 1 / 2 / 4 bytes
    const std::uint32_t v = f.data[4] | (f.data[5] << 8) |
                            (static_cast<std::uint32_t>(f.data[6]) << 16) |
                            (static_cast<std::uint32_t>(f.data[7]) << 24);
    if (index == 0x1800 && sub == 2) {
      n.tx_type = static_cast<std::uint8_t>(v);
      return reply(0x60, 0);
    }
    if (index == 0x1800 && sub == 5) {
      n.event_timer_ms = static_cast<std::uint16_t>(v);
      n.next_event = monotonic_ns();
      return reply(0x60, 0);
    }
    if (index == 0x6000) return abort(0x06010002);
    return abort(0x06020000);
  }
  abort(0x05040001);  // command specifier not valid (CiA 301 §7.2.4.3.17)
}

void CanSensorSim::handle(const CanFrame& f) {
  std::lock_guard lock(mu_);
  if (f.extended) return;
  if (f.id == 0x000 && f.len >= 2) {  // NMT (docs/devices.md §3)
    ++counters_.nmt_commands;
    for (auto& n : nodes_) {
      if (f.data[1] != 0 && f.data[1] != n.cfg.node) continue;
      switch (f.data[0]) {
        case 0x01:
          n.nmt = 0x05;
          n.next_event = monotonic_ns();
          break;
        case 0x02:
          n.nmt = 0x04;
          break;
        case 0x80:
          n.nmt = 0x7F;
          break;
        case 0x81:
        case 0x82:
          n.nmt = 0x7F;
          n.tx_type = 0x01;
          n.event_timer_ms = 0;
          n.boot_pending = true;
          break;
        default:
          break;
      }
    }
    return;
  }
  if (f.id == 0x080 && f.len == 0) {  // SYNC
    ++counters_.syncs;
    for (auto& n : nodes_)
      if (n.nmt == 0x05 && n.tx_type == 0x01) send_tpdo(n);
    return;
  }
  for (auto& n : nodes_)
    if (f.id == 0x600u + n.cfg.node && f.len == 8 && n.nmt != 0x04) handle_sdo(n, f);
}

std::int64_t CanSensorSim::tick(std::int64_t now) {
  std::lock_guard lock(mu_);
  std::int64_t next = kNever;
  for (auto& n : nodes_) {
    if (n.boot_pending) {
      send(frame(0x700u + n.cfg.node, false, {0x00}));  // boot-up
      n.boot_pending = false;
      n.next_heartbeat = now + n.cfg.heartbeat_ms * kNsPerMs;
    }
    if (n.cfg.heartbeat_ms > 0) {
      if (now >= n.next_heartbeat) {
        if (n.heartbeat_on) send(frame(0x700u + n.cfg.node, false, {n.nmt}));
        n.next_heartbeat = now + n.cfg.heartbeat_ms * kNsPerMs;
      }
      next = std::min(next, n.next_heartbeat);
    }
    if (n.nmt == 0x05 && (n.tx_type == 0xFE || n.tx_type == 0xFF) && n.event_timer_ms > 0) {
      if (now >= n.next_event) {
        send_tpdo(n);
        n.next_event = std::max(n.next_event + n.event_timer_ms * kNsPerMs, now);
      }
      next = std::min(next, n.next_event);
    }
  }
  for (auto& s : j1939_) {
    if (now >= s.next) {
      const double d = s.plus ? s.cfg.noise_deg : -s.cfg.noise_deg;
      s.plus = !s.plus;
      // ID: priority 3, PGN, SA (docs/devices.md §4); data little endian.
      if (!s.cfg.ssi2) {
        const auto p =
            static_cast<std::uint32_t>(std::lround((s.cfg.pitch_deg + d + 64.0) / 0.002));
        const auto r = static_cast<std::uint32_t>(std::lround((s.cfg.roll_deg + d + 64.0) / 0.002));
        send(frame(0x0CF01300u | s.cfg.source, true,
                   {byte(p, 0), byte(p, 1), byte(r, 0), byte(r, 1), 0x00, 0x7D, 0x00, 0x04}));
      } else {
        const auto p =
            static_cast<std::uint32_t>(std::lround((s.cfg.pitch_deg + d + 250.0) * 32768.0));
        const auto r =
            static_cast<std::uint32_t>(std::lround((s.cfg.roll_deg + d + 250.0) * 32768.0));
        send(frame(
            0x0CF02900u | s.cfg.source, true,
            {byte(p, 0), byte(p, 1), byte(p, 2), byte(r, 0), byte(r, 1), byte(r, 2), 0x00, 0x04}));
      }
      ++counters_.j1939_frames;
      s.next = s.next == 0 ? now + s.cfg.period_ms * kNsPerMs
                           : std::max(s.next + s.cfg.period_ms * kNsPerMs, now);
    }
    next = std::min(next, s.next);
  }
  return next;
}

void CanSensorSim::run() {
  while (!stop_) {
    const std::int64_t now = monotonic_ns();
    const std::int64_t next = std::min(tick(now), now + 20 * kNsPerMs);  // also checks stop_
    for (;;) {
      auto f = ch_.read(mono_time(next));
      if (!f) {  // the other end has gone
        finished_ = true;
        return;
      }
      if (!*f) break;
      handle(**f);
    }
  }
}

}  // namespace plumb::drivers
