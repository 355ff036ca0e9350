// SPDX-License-Identifier: Apache-2.0
// The simulated bus: its pty, the request framing, line timing, sending and the records of
// exchanges (sim_bus.hpp; the replies and faults are in sim_bus_answer.cpp).
#include "plumb/sim/sim_bus.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <poll.h>
#include <pty.h>
#include <spdlog/spdlog.h>
#include <sys/stat.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <set>
#include <thread>

#include "plumb/time.hpp"

namespace plumb::sim {

namespace {

std::uint64_t splitmix(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

}  // namespace

Result<std::unique_ptr<SimBus>> SimBus::create(BusSpec spec, std::uint64_t seed,
                                               std::string link_path) {
  std::unique_ptr<SimBus> bus(new SimBus());
  bus->spec_ = std::move(spec);
  bus->seed_ = seed;
  bus->link_path_ = std::move(link_path);
  bus->bus_rng_.seed(splitmix(seed ^ std::hash<std::string>{}(bus->spec_.name)));
  if (bus->spec_.baud <= 0) return fail(Errc::invalid_argument, "baud must be > 0");
  std::set<int> addresses;
  for (std::size_t i = 0; i < bus->spec_.sensors.size(); ++i) {
    const auto& s = bus->spec_.sensors[i];
    auto p = find_profile(s.preset);
    if (!p) {
      std::string names;
      for (const auto& n : profile_names()) names += (names.empty() ? "" : ", ") + n;
      return fail(Errc::invalid_argument,
                  fmt::format("sensor {}: unknown preset '{}'; valid: {}", s.id, s.preset, names));
    }
    if (i == 0)
      bus->family_ = p->family;
    else if (p->family != bus->family_)
      return fail(
          Errc::invalid_argument,
          fmt::format("bus {}: sensor {} mixes Modbus and BCD devices", bus->spec_.name, s.id));
    Sensor sensor;
    sensor.spec = s;
    sensor.profile = *p;
    sensor.address = s.address >= 0 ? s.address : p->default_address;
    if (!addresses.insert(sensor.address).second)
      return fail(Errc::invalid_argument,
                  fmt::format("bus {}: address {} used twice", bus->spec_.name, sensor.address));
    sensor.rng.seed(splitmix(seed + 7919 * (i + 1) + std::hash<std::string>{}(bus->spec_.name)));
    bus->sensors_.push_back(std::move(sensor));
  }
  if (auto s = bus->open_pty(); !s) return unexpected(s.error());
  return bus;
}

SimBus::~SimBus() {
  stop();
  close_pty();
}

Status SimBus::open_pty() {
  int m = -1;
  int s = -1;
  char name[256] = {};
  if (::openpty(&m, &s, name, nullptr, nullptr) != 0)
    return fail(Errc::io_error, fmt::format("openpty: {}", std::strerror(errno)));
  UniqueFd master(m);
  UniqueFd slave(s);
  termios tio{};
  ::tcgetattr(s, &tio);
  ::cfmakeraw(&tio);  // no echo, no line discipline before a client configures the port
  ::tcsetattr(s, TCSANOW, &tio);
  ::fcntl(m, F_SETFL, ::fcntl(m, F_GETFL) | O_NONBLOCK);
  ::fcntl(m, F_SETFD, FD_CLOEXEC);
  ::fcntl(s, F_SETFD, FD_CLOEXEC);
  if (!link_path_.empty()) {
    struct stat st {};
    if (::lstat(link_path_.c_str(), &st) == 0) {
      if (!S_ISLNK(st.st_mode))
        return fail(Errc::io_error, fmt::format("{} exists and is not a symlink", link_path_));
      ::unlink(link_path_.c_str());
    }
    if (::symlink(name, link_path_.c_str()) != 0)
      return fail(Errc::io_error, fmt::format("symlink {}: {}", link_path_, std::strerror(errno)));
  }
  std::lock_guard lock(mu_);
  master_ = std::move(master);
  slave_hold_ = std::move(slave);
  slave_path_ = name;
  return {};
}

void SimBus::close_pty() noexcept {
  std::lock_guard lock(mu_);
  if (!link_path_.empty()) ::unlink(link_path_.c_str());
  master_.reset();
  slave_hold_.reset();
}

std::string SimBus::path() const {
  std::lock_guard lock(mu_);
  return link_path_.empty() ? slave_path_ : link_path_;
}

std::string SimBus::slave_path() const {
  std::lock_guard lock(mu_);
  return slave_path_;
}

bool SimBus::set_jingyan_setup(int address, int mode, int unit) {
  std::lock_guard lock(mu_);
  for (auto& s : sensors_) {
    if (s.address == address && s.spec.preset == "jingyan-tll90s") {
      s.spec.jingyan_mode = mode;
      s.spec.jingyan_unit = unit;
      return true;
    }
  }
  return false;
}

void SimBus::inject(int address, FaultKind kind, long count) {
  std::lock_guard lock(mu_);
  for (auto& s : sensors_) {
    if (s.address == address) {
      s.manual_kind = kind;
      s.manual_left = count;
    }
  }
}

void SimBus::disconnect_for(double duration_ms) {
  std::lock_guard lock(mu_);
  pending_disconnect_ms_ = duration_ms;
}

void SimBus::on_exchange(std::function<void(const Exchange&)> fn) { on_exchange_ = std::move(fn); }
void SimBus::on_bytes(
    std::function<void(std::int64_t, std::int64_t, bool, const std::vector<std::uint8_t>&)> fn) {
  on_bytes_ = std::move(fn);
}

std::vector<Exchange> SimBus::exchanges() const {
  std::lock_guard lock(mu_);
  return log_;
}

long SimBus::requests_to(int address) const {
  std::lock_guard lock(mu_);
  for (const auto& s : sensors_)
    if (s.address == address) return s.requests;
  return 0;
}

long SimBus::config_commands() const {
  std::lock_guard lock(mu_);
  return config_commands_;
}

Truth SimBus::truth(std::size_t sensor, std::int64_t utc_ns) const {
  const double t_s = static_cast<double>(utc_ns - start_utc_ns_) * 1e-9;
  const auto& s = sensors_.at(sensor);
  if (s.rig) {
    const PlatformTilt p = s.rig->state_at(s.rig->t_s_of_utc(utc_ns));
    const PlatformOverride o{p.x_deg, p.y_deg, p.temperature_c};
    return truth_at(s.spec, utc_ns, t_s, &o);
  }
  return truth_at(s.spec, utc_ns, t_s);
}

Truth SimBus::truth_of(const Sensor& s, std::int64_t utc_ns, std::int64_t mono_ns,
                       double t_s) const {
  if (!s.rig) return truth_at(s.spec, utc_ns, t_s);
  const PlatformTilt p = s.rig->state_at(s.rig->t_s_of_mono(mono_ns));
  const PlatformOverride o{p.x_deg, p.y_deg, p.temperature_c};
  return truth_at(s.spec, utc_ns, t_s, &o);
}

bool SimBus::attach_rig(const std::string& sensor_id, std::shared_ptr<const CalibrationRig> rig) {
  for (auto& s : sensors_)
    if (s.spec.id == sensor_id) {
      s.rig = std::move(rig);
      return true;
    }
  return false;
}

void SimBus::start() {
  if (thread_.joinable()) return;
  stop_ = false;
  start_mono_ = mono_now();
  start_utc_ns_ = utc_ns();
  thread_ = std::thread([this] { run(); });
}

void SimBus::stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
}

Nanos SimBus::char_time() const noexcept {
  // start + data + parity + stop bits (Modbus over Serial Line v1.02 §2.5.1).
  const int bits = 1 + spec_.data_bits + (spec_.parity == 'N' ? 0 : 1) + spec_.stop_bits;
  return Nanos(static_cast<std::int64_t>(bits) * kNsPerS / spec_.baud);
}

bool SimBus::sleep_until(MonoTime until) {
  using namespace std::chrono_literals;
  while (!stop_) {
    const Nanos left = until - mono_now();
    if (left <= 0ns) return true;
    std::this_thread::sleep_for(std::min<Nanos>(left, 20ms));  // and look at stop_ again
  }
  return false;
}

void SimBus::run() {
  std::vector<std::uint8_t> buf;
  MonoTime last_rx{};
  // Scripted bus-level disconnects (seconds since start).
  std::vector<bool> done(spec_.faults.size(), false);
  // A partial request is dropped after this much silence (3.5 characters, Serial Line §2.5.1.1,
  // but never less than 5 ms: a pty delivers bytes in scheduler-sized bursts).
  const Nanos gap = std::max<Nanos>(char_time() * 7 / 2, std::chrono::milliseconds(5));
  while (!stop_) {
    double disc_ms = 0.0;
    {
      std::lock_guard lock(mu_);
      disc_ms = pending_disconnect_ms_;
      pending_disconnect_ms_ = 0.0;
    }
    const double t_s = std::chrono::duration<double>(mono_now() - start_mono_).count();
    for (std::size_t i = 0; i < spec_.faults.size(); ++i) {
      const auto& f = spec_.faults[i];
      if (!done[i] && f.kind == FaultKind::disconnect && t_s >= f.start_s) {
        done[i] = true;
        disc_ms = f.duration_s * 1000.0;
      }
    }
    if (disc_ms > 0.0) {
      spdlog::info("plumbsim {}: disconnect for {} ms", spec_.name, disc_ms);
      close_pty();
      if (!sleep_until(mono_now() + Nanos(static_cast<std::int64_t>(disc_ms * 1e6)))) return;
      if (auto s = open_pty(); !s) {
        spdlog::error("plumbsim {}: reconnect failed: {}", spec_.name, s.error().message);
        return;
      }
      spdlog::info("plumbsim {}: reconnected as {}", spec_.name, slave_path());
      buf.clear();
    }
    int fd = -1;
    {
      std::lock_guard lock(mu_);
      fd = master_.get();
    }
    pollfd p{fd, POLLIN, 0};
    const int r = ::poll(&p, 1, 20);
    if (r < 0 && errno != EINTR) return;
    if (r > 0 && (p.revents & POLLIN)) {
      std::uint8_t tmp[512];
      const ssize_t n = ::read(fd, tmp, sizeof tmp);
      if (n > 0) {
        const MonoTime now = mono_now();
        if (!buf.empty() && now - last_rx > gap) buf.clear();  // stale partial frame
        buf.insert(buf.end(), tmp, tmp + n);
        last_rx = now;
        if (on_bytes_)
          on_bytes_(to_mono_ns(now), utc_ns(), false, std::vector<std::uint8_t>(tmp, tmp + n));
      }
    } else if (r > 0) {
      // POLLHUP without data cannot happen while slave_hold_ is open; do not spin if it does.
      ::usleep(5000);
    }
    if (family_ == Family::modbus)
      handle_modbus(buf);
    else
      handle_bcd(buf);
    if (!buf.empty() && mono_now() - last_rx > gap) buf.clear();
  }
}

void SimBus::handle_modbus(std::vector<std::uint8_t>& buf) {
  // Every request this simulator understands is 8 bytes: 0x03/0x04 reads and 0x06 writes
  // (MB App Protocol §6.3, §6.4, §6.6).
  while (buf.size() >= 8) {
    const MonoTime rx = mono_now();
    std::vector<std::uint8_t> req(buf.begin(), buf.begin() + 8);
    const std::uint16_t crc = sim_crc16(std::span(req).first(6));
    if (req[6] != (crc & 0xFF) || req[7] != (crc >> 8)) {
      buf.erase(buf.begin());  // not a frame boundary: resynchronise byte by byte
      continue;
    }
    buf.erase(buf.begin(), buf.begin() + 8);
    const int address = req[0];
    Sensor* s = nullptr;
    for (auto& c : sensors_)
      if (c.address == address) s = &c;
    if (s == nullptr) continue;  // another slave's request (or broadcast): stay silent
    const std::uint8_t fn = req[1];
    const auto start = static_cast<std::uint16_t>((req[2] << 8) | req[3]);
    const auto count = static_cast<std::uint16_t>((req[4] << 8) | req[5]);
    answer(*s, 8, fn, start, count, fn != 0x03 && fn != 0x04, rx);
  }
}

void SimBus::handle_bcd(std::vector<std::uint8_t>& buf) {
  for (;;) {
    // Resynchronise on a header byte of a device on this bus (docs/devices.md §2: Bewis 0x77 and
    // RION 0x68 share the framing, so one RS-485 bus may carry both).
    const auto is_header = [this](std::uint8_t b) {
      if (sensors_.empty()) return b == 0x77;
      for (const auto& c : sensors_) {
        if (c.profile.header == b) return true;
      }
      return false;
    };
    while (!buf.empty() && !is_header(buf[0])) buf.erase(buf.begin());
    if (buf.size() < 2) return;
    const std::size_t len = std::size_t{buf[1]} + 1;
    if (len < 5 || len > 64) {
      buf.erase(buf.begin());
      continue;
    }
    if (buf.size() < len) return;
    std::vector<std::uint8_t> req(buf.begin(), buf.begin() + static_cast<long>(len));
    if (sim_sum8(std::span(req).subspan(1, len - 2)) != req.back()) {
      buf.erase(buf.begin());
      continue;
    }
    buf.erase(buf.begin(), buf.begin() + static_cast<long>(len));
    const MonoTime rx = mono_now();
    for (auto& s : sensors_) {
      if (s.profile.header != req[0]) continue;  // the other family's device
      const std::size_t w = s.profile.address_width;
      if (len != 1 + 1 + w + 1 + 1 && len != 1 + 1 + w + 1 + 2) continue;  // other widths
      std::uint32_t addr = 0;
      for (std::size_t i = 0; i < w; ++i) addr = (addr << 8) | req[2 + i];
      if (static_cast<int>(addr) != s.address) continue;
      const std::uint8_t cmd = req[2 + w];
      answer(s, len, cmd, 0, 0, cmd != 0x04 && cmd != 0x01 && cmd != 0x02, rx);
      break;
    }
  }
}

void SimBus::send(std::vector<std::uint8_t> bytes, MonoTime due) {
  if (!sleep_until(due)) return;
  int fd = -1;
  {
    std::lock_guard lock(mu_);
    fd = master_.get();
  }
  std::size_t done = 0;
  const MonoTime give_up = mono_now() + std::chrono::milliseconds(500);
  while (done < bytes.size() && mono_now() < give_up && !stop_) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n > 0)
      done += static_cast<std::size_t>(n);
    else if (n < 0 && errno != EAGAIN && errno != EINTR)
      break;
    else
      ::usleep(200);
  }
  if (on_bytes_) on_bytes_(monotonic_ns(), utc_ns(), true, bytes);
}

}  // namespace plumb::sim
