// SPDX-License-Identifier: Apache-2.0
// plumbsim: a simulated tower of inclinometers on pseudo-terminals (usage in sim/README.md).
#include <fmt/format.h>
#include <poll.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <csignal>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <iostream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

#include "plumb/sim/gsi_writer.hpp"
#include "plumb/sim/scenario_json.hpp"
#include "plumb/sim/sim_bus.hpp"
#include "plumb/time.hpp"
#include "plumb/time_text.hpp"
#include "plumb/version.hpp"

namespace {

std::string iso_utc(std::int64_t utc_ns) { return plumb::format_rfc3339_utc_ms(utc_ns); }

std::string hex(const std::vector<std::uint8_t>& b) {
  std::string s;
  for (auto x : b) s += fmt::format("{}{:02X}", s.empty() ? "" : " ", x);
  return s;
}

// Writes `text` to `path` through a temporary file and a rename, so a reader never sees half.
bool write_atomically(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) return false;
    out << text;
    if (!out.flush()) return false;
  }
  return std::rename(tmp.c_str(), path.c_str()) == 0;
}

// The calibration rig's driver: prints its events on stdout as they happen, writes the GSI
// job and the truth file, and in command mode starts a position on each "next" line on stdin.
class RigRunner {
 public:
  RigRunner(plumb::sim::CalibrationRig& rig, plumb::sim::SensorSpec sensor, std::string gsi_path,
            std::string truth_path, std::mutex& out_mu)
      : rig_(rig),
        sensor_(std::move(sensor)),
        gsi_path_(std::move(gsi_path)),
        truth_path_(std::move(truth_path)),
        out_mu_(out_mu) {}

  void start() {
    write_files(0.0);
    thread_ = std::thread([this] { run(); });
    if (rig_.spec().advance == plumb::sim::RigAdvance::command)
      input_ = std::thread([this] { read_commands(); });
  }
  void stop() {
    {
      std::lock_guard lock(mu_);
      stop_ = true;
    }
    cv_.notify_all();
    if (thread_.joinable()) thread_.join();
    if (input_.joinable()) input_.join();
  }

 private:
  double now_t_s() const { return rig_.t_s_of_mono(plumb::monotonic_ns()); }

  void write_files(double t_s) {
    if (!gsi_path_.empty()) {
      const auto job =
          plumb::sim::write_gsi_job(rig_.job_until(t_s), plumb::sim::gsi_options_of(rig_.spec()));
      if (!write_atomically(gsi_path_, job)) spdlog::error("cannot write {}", gsi_path_);
    }
    if (!truth_path_.empty() &&
        !write_atomically(truth_path_, plumb::sim::rig_truth_json(rig_, sensor_)))
      spdlog::error("cannot write {}", truth_path_);
  }

  void emit(const plumb::sim::RigEvent& e) {
    nlohmann::json j{{"calibration", e.kind},
                     {"position", e.position},
                     {"positions", rig_.positions()},
                     {"utc", iso_utc(rig_.utc_of_t_s(e.t_s))},
                     {"utc_ns", rig_.utc_of_t_s(e.t_s)}};
    if (e.kind == "observed" || e.kind == "done") j["gsi"] = gsi_path_;
    std::lock_guard lock(out_mu_);
    std::cout << j.dump() << std::endl;
  }

  void run() {
    std::size_t printed = 0;
    std::unique_lock lock(mu_);
    while (!stop_) {
      const double now = now_t_s();
      const auto events = rig_.events_until(now);
      bool files = false;
      for (std::size_t i = printed; i < events.size(); ++i)
        files = files || events[i].kind == "observed" || events[i].kind == "moving";
      if (files) write_files(now);  // before the events, so a reader finds the file complete
      for (std::size_t i = printed; i < events.size(); ++i) emit(events[i]);
      printed = events.size();
      const double next = rig_.next_event_after(now);
      double wait_s = 0.25;
      if (!std::isnan(next)) wait_s = std::clamp(next - now, 0.0, 0.25);
      cv_.wait_for(lock, std::chrono::nanoseconds(static_cast<std::int64_t>(wait_s * 1e9) + 1));
    }
  }

  void read_commands() {
    std::string line;
    while (true) {
      {
        std::lock_guard lock(mu_);
        if (stop_) return;
      }
      pollfd p{STDIN_FILENO, POLLIN, 0};
      const int r = ::poll(&p, 1, 100);
      if (r < 0 && errno == EINTR) continue;
      if (r <= 0) continue;
      char c = 0;
      const ssize_t n = ::read(STDIN_FILENO, &c, 1);
      if (n <= 0) return;  // stdin closed: no more commands
      if (c != '\n') {
        line.push_back(c);
        continue;
      }
      if (line == "next") {
        const int k = rig_.advance(now_t_s());
        if (k == 0) spdlog::warn("calibration: 'next' but every position has been set");
        cv_.notify_all();
      } else if (!line.empty()) {
        spdlog::warn("calibration: unknown command '{}' (commands: next)", line);
      }
      line.clear();
    }
  }

  plumb::sim::CalibrationRig& rig_;
  plumb::sim::SensorSpec sensor_;
  std::string gsi_path_, truth_path_;
  std::mutex& out_mu_;
  std::mutex mu_;
  std::condition_variable cv_;
  bool stop_ = false;
  std::thread thread_, input_;
};

}  // namespace

int main(int argc, char** argv) {
  spdlog::set_default_logger(spdlog::stderr_color_mt("plumbsim"));
  spdlog::set_pattern("plumbsim: %l: %v");

  CLI::App app{"plumbsim - a simulated tower of inclinometers on pseudo-terminals"};
  std::string scenario_path, link_dir, capture_path, truth_path, calib_gsi_path, calib_truth_path;
  std::vector<std::string> quick_sensors;
  int baud = 9600;
  std::string parity = "N";
  double turnaround_ms = 0.0;
  bool byte_timing = false;
  double duration_s = 0.0;
  std::uint64_t seed = 1;
  app.add_option("--scenario,--config", scenario_path, "scenario file (JSON, see sim/README.md)");
  app.add_option("--sensor", quick_sensors,
                 "without --scenario: one bus with PRESET[@ADDRESS] sensors (repeatable)");
  app.add_option("--baud", baud, "without --scenario: baud rate")->capture_default_str();
  app.add_option("--parity", parity, "without --scenario: N, E or O")->capture_default_str();
  app.add_option("--turnaround-ms", turnaround_ms, "without --scenario: device turnaround");
  app.add_flag("--byte-timing", byte_timing, "without --scenario: emulate the line's byte timing");
  app.add_option("--seed", seed, "without --scenario: random seed");
  app.add_option("--link-dir", link_dir, "create DIR/<bus name> symlinks to the pty slaves");
  app.add_option("--capture", capture_path, "record every byte sent and received");
  app.add_option("--truth", truth_path, "write the ground truth of every request (JSON lines)");
  app.add_option("--calib-gsi", calib_gsi_path,
                 "calibration rig: write the total station's GSI-16 job here");
  app.add_option("--calib-truth", calib_truth_path,
                 "calibration rig: write the true mounting and attitudes here (JSON)");
  app.set_version_flag("--version", std::string("plumbsim ") + plumb::kVersionLineSuffix,
                       "print the version and the commit it was built from, and exit");
  app.add_option("--duration-s", duration_s, "stop after this many seconds (0: at SIGINT/SIGTERM)");
  CLI11_PARSE(app, argc, argv);

  plumb::sim::TowerSpec tower;
  if (!scenario_path.empty()) {
    auto t = plumb::sim::load_scenario(scenario_path);
    if (!t) {
      spdlog::error("{}", t.error().message);
      return 3;
    }
    tower = std::move(*t);
  } else {
    if (quick_sensors.empty()) {
      spdlog::error("give --scenario FILE or at least one --sensor PRESET[@ADDRESS]");
      return 2;
    }
    plumb::sim::BusSpec bus;
    bus.name = "bus0";
    bus.baud = baud;
    bus.parity = parity.empty() ? 'N' : parity[0];
    bus.turnaround_ms = turnaround_ms;
    bus.byte_timing = byte_timing;
    for (const auto& q : quick_sensors) {
      plumb::sim::SensorSpec s;
      const auto at = q.find('@');
      s.preset = q.substr(0, at);
      if (at != std::string::npos) s.address = std::stoi(q.substr(at + 1), nullptr, 0);
      s.id = fmt::format("s{}", bus.sensors.size() + 1);
      bus.sensors.push_back(s);
    }
    tower.seed = seed;
    tower.buses.push_back(bus);
  }

  // Block the stop signals before any thread starts; the main thread waits for them.
  sigset_t stop_set;
  sigemptyset(&stop_set);
  sigaddset(&stop_set, SIGINT);
  sigaddset(&stop_set, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_set, nullptr);

  auto created = plumb::sim::SimTower::create(tower, link_dir);
  if (!created) {
    spdlog::error("{}", created.error().message);
    return 3;
  }
  auto& sim = **created;

  std::mutex out_mu;
  std::ofstream capture, truth;
  std::unique_ptr<RigRunner> rig_runner;
  if (sim.rig()) {
    plumb::sim::SensorSpec cal_sensor;
    for (const auto& b : tower.buses)
      for (const auto& s : b.sensors)
        if (s.id == tower.calibration->sensor) cal_sensor = s;
    rig_runner = std::make_unique<RigRunner>(*sim.rig(), cal_sensor, calib_gsi_path,
                                             calib_truth_path, out_mu);
  } else if (!calib_gsi_path.empty() || !calib_truth_path.empty()) {
    spdlog::error("--calib-gsi/--calib-truth need a scenario with a calibration block");
    return 2;
  }
  if (!capture_path.empty()) {
    capture.open(capture_path);
    capture << "# Device: plumbsim\n# Bus: ";
    for (const auto& b : tower.buses)
      capture << fmt::format("{} {} {}{}{}; ", b.name, b.baud, b.data_bits, b.parity, b.stop_bits);
    capture << "\n# Date: " << iso_utc(plumb::utc_ns()) << "\n# Source: plumbsim recording\n"
            << "# Format: <utc> <bus> <'>' master to device | '<' device to master> <hex bytes>\n";
  }
  if (!truth_path.empty()) truth.open(truth_path);
  for (auto& bus : sim.buses()) {
    const std::string name = bus->spec().name;
    if (capture.is_open())
      bus->on_bytes(
          [&, name](std::int64_t, std::int64_t utc, bool tx, const std::vector<std::uint8_t>& b) {
            std::lock_guard lock(out_mu);
            capture << iso_utc(utc) << ' ' << name << (tx ? " < " : " > ") << hex(b) << '\n';
            capture.flush();
          });
    if (truth.is_open())
      bus->on_exchange([&](const plumb::sim::Exchange& e) {
        nlohmann::json j{{"utc", iso_utc(e.utc_ns)},
                         {"utc_ns", e.utc_ns},
                         {"bus", e.bus},
                         {"sensor", e.sensor_id},
                         {"address", e.address},
                         {"fault", plumb::sim::to_string(e.fault)},
                         {"replied", e.replied},
                         {"xt_deg", e.truth.xt_deg},
                         {"yt_deg", e.truth.yt_deg},
                         {"sx_deg", e.truth.sx_deg},
                         {"sy_deg", e.truth.sy_deg},
                         {"x_deg", e.truth.device_x_deg},
                         {"y_deg", e.truth.device_y_deg},
                         {"temperature_c", e.truth.temperature_c},
                         {"reported_x_deg", e.reported.x_deg},
                         {"reported_y_deg", e.reported.y_deg}};
        if (e.config_command) j["config_command"] = true;
        std::lock_guard lock(out_mu);
        truth << j.dump() << '\n';
        truth.flush();
      });
  }
  sim.start();
  {
    std::lock_guard lock(out_mu);
    for (auto& bus : sim.buses()) {
      nlohmann::json j{
          {"bus", bus->spec().name}, {"path", bus->path()}, {"pty", bus->slave_path()}};
      std::cout << j.dump() << std::endl;
    }
  }
  for (auto& bus : sim.can_buses()) {
    nlohmann::json j{{"bus", bus->spec().name},
                     {"path", bus->path()},
                     {"protocol", bus->protocol()},
                     {"interface", bus->interface()}};
    std::cout << j.dump() << std::endl;
  }
  if (rig_runner) rig_runner->start();
  spdlog::info("running; SIGINT or SIGTERM stops");
  timespec wait{
      static_cast<time_t>(duration_s),
      static_cast<long>((duration_s - static_cast<double>(static_cast<time_t>(duration_s))) * 1e9)};
  if (duration_s > 0) {
    while (sigtimedwait(&stop_set, nullptr, &wait) < 0 && errno == EINTR) {
    }
  } else {
    int sig = 0;
    sigwait(&stop_set, &sig);
  }
  if (rig_runner) rig_runner->stop();
  sim.stop();
  return 0;
}
