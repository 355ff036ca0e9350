// SPDX-License-Identifier: Apache-2.0
// SimCanBus: a unix SEQPACKET listener playing CAN sensors to each client (sim_can_bus.hpp).
#include "plumb/sim/sim_can_bus.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <set>

#include "plumb/drivers/can_bus.hpp"
#include "plumb/time.hpp"

namespace plumb::sim {
namespace {

// Default noise per driver: one step of the device's resolution (CiA 410 0x6000 = 10, i.e.
// 0.01 deg, as CanSensorSim's nodes; J1939 SSI 0.002 deg/bit, docs/devices.md §4).
double default_noise_deg(const std::string& preset) {
  return preset == drivers::kDriverCia410 ? 0.01 : 0.002;
}

}  // namespace

bool is_can_bus(const BusSpec& spec) {
  if (!spec.protocol.empty())
    return spec.protocol == drivers::kProtocolCanopen || spec.protocol == drivers::kProtocolJ1939;
  return !spec.sensors.empty() && drivers::can_protocol_of(spec.sensors.front().preset).has_value();
}

Result<std::unique_ptr<SimCanBus>> SimCanBus::create(BusSpec spec, std::uint64_t seed,
                                                     std::string path) {
  std::unique_ptr<SimCanBus> bus(new SimCanBus());
  bus->spec_ = std::move(spec);
  bus->path_ = std::move(path);
  const std::string& name = bus->spec_.name;
  std::set<int> addresses;
  for (std::size_t i = 0; i < bus->spec_.sensors.size(); ++i) {
    const auto& s = bus->spec_.sensors[i];
    auto proto = drivers::can_protocol_of(s.preset);
    if (!proto)
      return fail(Errc::invalid_argument,
                  fmt::format("bus {}: sensor {}: {}", name, s.id, proto.error().message));
    if (bus->protocol_.empty())
      bus->protocol_ = !bus->spec_.protocol.empty() ? bus->spec_.protocol : *proto;
    if (*proto != bus->protocol_)
      return fail(Errc::invalid_argument, fmt::format("bus {}: sensor {} ({}) does not speak {}",
                                                      name, s.id, s.preset, bus->protocol_));
    Sensor sensor;
    sensor.spec = s;
    sensor.ssi2 = s.preset == drivers::kDriverJ1939Ssi2;
    const bool canopen = *proto == drivers::kProtocolCanopen;
    // CanSensorSim's defaults: node 1, source address 0x80.
    sensor.address = s.address >= 0 ? s.address : (canopen ? 1 : 0x80);
    if (canopen && (sensor.address < 1 || sensor.address > 127))
      return fail(Errc::invalid_argument,
                  fmt::format("bus {}: sensor {}: node id {} not in 1..127 (CiA 301)", name, s.id,
                              sensor.address));
    if (!canopen && sensor.address > 253)  // J1939-81: 254 null, 255 global
      return fail(Errc::invalid_argument,
                  fmt::format("bus {}: sensor {}: source address {} not in 0..253", name, s.id,
                              sensor.address));
    if (!addresses.insert(sensor.address).second)
      return fail(Errc::invalid_argument,
                  fmt::format("bus {}: address {} used twice", name, sensor.address));
    sensor.rng.seed(seed ^ (std::hash<std::string>{}(s.id) + 0x9E3779B97F4A7C15ULL));
    bus->sensors_.push_back(std::move(sensor));
  }
  if (bus->sensors_.empty())
    return fail(Errc::invalid_argument, fmt::format("bus {}: no sensors", name));
  auto l = drivers::CanChannel::listen_unix(bus->path_);
  if (!l) return fail(Errc::io_error, fmt::format("bus {}: {}", name, l.error().message));
  bus->listener_ = std::move(*l);
  return bus;
}

SimCanBus::~SimCanBus() {
  stop();
  if (listener_.valid()) ::unlink(path_.c_str());  // the socket file this bus created
}

void SimCanBus::start() {
  if (thread_.joinable()) return;
  start_utc_ns_ = utc_ns();
  stop_ = false;
  thread_ = std::thread([this] { run(); });
}

void SimCanBus::stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  std::lock_guard lock(mu_);
  sims_.clear();  // each stops its thread
}

Truth SimCanBus::truth(std::size_t sensor, std::int64_t utc) const {
  const double t_s = static_cast<double>(utc - start_utc_ns_) / static_cast<double>(kNsPerS);
  return truth_at(sensors_.at(sensor).spec, utc, t_s);
}

void SimCanBus::update(drivers::CanSensorSim& sim, bool initial, std::int64_t utc) {
  for (std::size_t i = 0; i < sensors_.size(); ++i) {
    Sensor& s = sensors_[i];
    const Truth t = truth(i, utc);
    const auto a = static_cast<std::uint8_t>(s.address);
    const double noise = s.spec.noise_deg.value_or(default_noise_deg(s.spec.preset));
    if (protocol_ == drivers::kProtocolCanopen) {
      // The node has no noise of its own: Gaussian noise per update, then its resolution.
      std::normal_distribution<double> n(0.0, noise > 0 ? noise : 1e-12);
      const double nx = noise > 0 ? n(s.rng) : 0.0;
      const double ny = noise > 0 ? n(s.rng) : 0.0;
      if (initial) {
        drivers::CanSensorSim::CanopenNode node;
        node.node = a;
        node.long_deg = t.device_x_deg + nx;
        node.lateral_deg = t.device_y_deg + ny;
        sim.add(node);
      } else {
        sim.set_slope(a, t.device_x_deg + nx, t.device_y_deg + ny);
      }
    } else if (initial) {
      // J1939 sensors alternate +noise / -noise around the value (CanSensorSim).
      drivers::CanSensorSim::J1939Sensor j;
      j.source = a;
      j.ssi2 = s.ssi2;
      j.pitch_deg = t.device_x_deg;
      j.roll_deg = t.device_y_deg;
      j.noise_deg = noise;
      sim.add(j);
    } else {
      sim.set_pitch_roll(a, t.device_x_deg, t.device_y_deg);
    }
  }
}

void SimCanBus::add_client(drivers::CanChannel channel) {
  auto sim = std::make_unique<drivers::CanSensorSim>(std::move(channel));
  update(*sim, true, utc_ns());
  sim->start();
  ++accepted_;
  spdlog::info("bus {}: CAN client {} connected to {}", spec_.name, accepted_.load(), path_);
  std::lock_guard lock(mu_);
  sims_.push_back(std::move(sim));
}

void SimCanBus::run() {
  MonoTime next_update = mono_now();
  while (!stop_) {
    auto ch = drivers::CanChannel::accept_unix(listener_, next_update);
    if (ch) {
      add_client(std::move(*ch));
      continue;
    }
    if (ch.error().code != drivers::DriverErrc::timeout) {
      spdlog::error("bus {}: {}: {}", spec_.name, path_, ch.error().message);
      const std::int64_t pause = monotonic_ns() + kUpdatePeriodMs * kNsPerMs;
      while (!stop_ && monotonic_ns() < pause) {
        timespec ts{0, 10 * kNsPerMs};
        nanosleep(&ts, nullptr);
      }
    }
    std::lock_guard lock(mu_);
    std::erase_if(sims_, [](const auto& s) { return s->finished(); });  // clients gone
    const std::int64_t utc = utc_ns();
    for (auto& s : sims_) update(*s, false, utc);
    next_update = mono_now() + Millis(kUpdatePeriodMs);
  }
}

}  // namespace plumb::sim
