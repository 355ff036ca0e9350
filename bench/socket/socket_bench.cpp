// SPDX-License-Identifier: Apache-2.0
// Socket request latency (issue 8): p50/p99 of `latest` and of a 30-day `history` (1,000
// points) with 1, 10 and 50 concurrent clients, against a bare `status` round trip with one
// client measured in the same run. Results: bench/README.md.
//
// A driver program, not Google Benchmark: it runs plumbsim (tower3) over ptys, a real
// Runtime (pollers, pipeline, storage writer) and the SocketServer in-process, serviced by a
// loop thread as plumbd's main loop does, on a database pre-filled with BulkLoader with N
// days of samples for the demo sensors (one every --step-s seconds: a 30-day history at
// 1,000 points reads hour rollups, whose count does not depend on the raw density).
//
//   plumb_socket_bench [--days 30] [--step-s 10] [--requests 200] [--dir D] [--reuse]
#include <fcntl.h>
#include <fmt/format.h>
#include <grp.h>
#include <poll.h>
#include <signal.h>
#include <spdlog/spdlog.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "plumb/config/config.hpp"
#include "plumb/daemon/runtime.hpp"
#include "plumb/daemon/socket_server.hpp"
#include "plumb/storage/bulk.hpp"
#include "plumb/time.hpp"

namespace {

using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;

struct Args {
  int days = 30;
  int step_s = 10;
  int requests = 200;  // per client and case
  std::string dir = "/tmp/plumb-socket-bench";
  bool reuse = false;
};

// One blocking client connection: request line out, reply line back.
class Client {
 public:
  explicit Client(const std::string& path) {
    fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    std::strncpy(a.sun_path, path.c_str(), sizeof(a.sun_path) - 1);
    ok_ = ::connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  }
  ~Client() {
    if (fd_ >= 0) ::close(fd_);
  }
  Client(const Client&) = delete;
  Client& operator=(const Client&) = delete;
  [[nodiscard]] bool ok() const { return ok_; }
  // The reply line, empty on failure.
  std::string call(const std::string& line) {
    if (::send(fd_, line.data(), line.size(), MSG_NOSIGNAL) != static_cast<ssize_t>(line.size())) {
      return {};
    }
    for (;;) {
      if (const auto nl = buf_.find('\n'); nl != std::string::npos) {
        std::string r = buf_.substr(0, nl);
        buf_.erase(0, nl + 1);
        return r;
      }
      char b[65536];
      const ssize_t n = ::recv(fd_, b, sizeof b, 0);
      if (n <= 0) return {};
      buf_.append(b, static_cast<std::size_t>(n));
    }
  }

 private:
  int fd_ = -1;
  bool ok_ = false;
  std::string buf_;
};

struct Stats {
  std::vector<double> ms;
  std::uint64_t busy = 0, failed = 0;
};

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const auto k = static_cast<std::size_t>(std::ceil(p * static_cast<double>(v.size()))) - 1;
  return v[std::min(k, v.size() - 1)];
}

// `clients` threads, each with its own connection, send `requests` requests back to back.
Stats run_case(const std::string& socket, int clients, int requests,
               const std::function<std::string(int, int)>& request) {
  std::vector<Stats> per(static_cast<std::size_t>(clients));
  std::vector<std::thread> ts;
  std::atomic<int> ready{0};
  std::atomic<bool> go{false};
  for (int c = 0; c < clients; ++c) {
    ts.emplace_back([&, c] {
      Client cl(socket);
      auto& st = per[static_cast<std::size_t>(c)];
      ready.fetch_add(1);
      while (!go.load()) std::this_thread::yield();
      if (!cl.ok()) {
        st.failed += static_cast<std::uint64_t>(requests);
        return;
      }
      for (int i = 0; i < requests; ++i) {
        const std::string line = request(c, i);
        const auto t0 = Clock::now();
        const std::string reply = cl.call(line);
        const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
        if (reply.find("\"ok\":true") != std::string::npos) {
          st.ms.push_back(ms);
        } else if (reply.find("\"name\":\"busy\"") != std::string::npos) {
          ++st.busy;
        } else {
          ++st.failed;
          if (st.failed == 1) spdlog::warn("client {}: {}", c, reply.substr(0, 200));
        }
      }
    });
  }
  while (ready.load() < clients) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  go.store(true);
  for (auto& t : ts) t.join();
  Stats all;
  for (auto& s : per) {
    all.ms.insert(all.ms.end(), s.ms.begin(), s.ms.end());
    all.busy += s.busy;
    all.failed += s.failed;
  }
  return all;
}

// N days of samples up to `end_utc_ns` for each sensor, BulkLoader (the writer's encoding and
// rollups), corrected with calibration 0 (none) values equal to the raw ones.
bool fill(const fs::path& db, const std::vector<std::string>& sensors, const Args& a,
          std::int64_t end_utc_ns) {
  auto loader = plumb::storage::BulkLoader::open(db, "socket-bench");
  if (!loader) {
    spdlog::error("{}", loader.error().message);
    return false;
  }
  std::mt19937_64 rng(42);
  std::normal_distribution<double> noise(0.0, 0.0005);
  const std::int64_t step = static_cast<std::int64_t>(a.step_s) * plumb::kNsPerS;
  const std::int64_t n = static_cast<std::int64_t>(a.days) * 86400 / a.step_s;
  const std::int64_t t0 = end_utc_ns - n * step;
  for (std::int64_t i = 0; i < n; ++i) {
    for (std::size_t k = 0; k < sensors.size(); ++k) {
      plumb::storage::Sample s;
      s.sensor_id = sensors[k];
      s.time.utc_ns = t0 + i * step + static_cast<std::int64_t>(k) * 1'000'000;
      s.time.mono_ns = s.time.utc_ns - t0 + 12 * plumb::kNsPerS;
      const double day = static_cast<double>(i * a.step_s) / 86400.0;
      s.x_deg = 0.35 + 0.002 * std::sin(day * 6.283) + noise(rng);
      s.y_deg = -0.12 + 0.001 * std::cos(day * 6.283) + noise(rng);
      plumb::storage::CorrectedTilt c;
      c.xt_deg = s.x_deg;
      c.yt_deg = s.y_deg;
      c.tilt_deg = std::hypot(c.xt_deg, c.yt_deg);
      c.lean_azimuth_deg = 40.0;
      c.calibration_id = 0;
      s.corrected = c;
      s.temperature_c = 15.0;
      if (auto st = (*loader)->add(s); !st) {
        spdlog::error("{}", st.error().message);
        return false;
      }
    }
  }
  if (auto st = (*loader)->finish(); !st) {
    spdlog::error("{}", st.error().message);
    return false;
  }
  return true;
}

bool wait_for_text(const std::string& path, const std::string& needle,
                   std::chrono::seconds timeout) {
  const auto end = Clock::now() + timeout;
  while (Clock::now() < end) {
    std::ifstream in(path);
    std::stringstream s;
    s << in.rdbuf();
    if (s.str().find(needle) != std::string::npos) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return false;
}

}  // namespace

int main(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    auto next = [&]() -> std::string { return i + 1 < argc ? argv[++i] : ""; };
    if (k == "--days")
      a.days = std::atoi(next().c_str());
    else if (k == "--step-s")
      a.step_s = std::atoi(next().c_str());
    else if (k == "--requests")
      a.requests = std::atoi(next().c_str());
    else if (k == "--dir")
      a.dir = next();
    else if (k == "--reuse")
      a.reuse = true;
    else {
      spdlog::error("unknown option {}; see the comment at the top of socket_bench.cpp", k);
      return 2;
    }
  }
  if (a.days < 1 || a.step_s < 1 || a.requests < 1) {
    spdlog::error("--days, --step-s and --requests must be positive");
    return 2;
  }
  spdlog::set_level(spdlog::level::warn);
  fs::create_directories(a.dir + "/bus");
  fs::create_directories(a.dir + "/state");
  fs::create_directories(a.dir + "/run");
  setenv("PLUMB_BUS_DIR", (a.dir + "/bus").c_str(), 1);
  setenv("STATE_DIRECTORY", (a.dir + "/state").c_str(), 1);
  setenv("RUNTIME_DIRECTORY", (a.dir + "/run").c_str(), 1);
  auto cfg = plumb::config::parse(plumb::config::embedded_default(), "embedded");
  if (!cfg) {
    spdlog::error("{}", cfg.error().message());
    return 1;
  }
  std::vector<std::string> sensors;
  for (const auto& s : cfg->sensors) sensors.push_back(s.id);
  const fs::path db = cfg->storage.path;
  // Up to a minute ago, so that the live samples of the run follow the generated ones.
  const std::int64_t end_utc_ns = plumb::utc_ns() - 60 * plumb::kNsPerS;
  if (!a.reuse || !fs::exists(db)) {
    for (const char* ext : {"", "-wal", "-shm", ".calibrations.json"})
      fs::remove(db.string() + ext);
    const auto t = Clock::now();
    if (!fill(db, sensors, a, end_utc_ns)) return 1;
    spdlog::warn("generated {} d x {} sensors, one sample per {} s, in {:.0f} s", a.days,
                 sensors.size(), a.step_s, std::chrono::duration<double>(Clock::now() - t).count());
  }

  const pid_t sim = fork();
  if (sim == 0) {
    const std::string out = a.dir + "/sim.out";
    const int o = open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int e = open("/dev/null", O_WRONLY);
    dup2(o, 1);
    dup2(e, 2);
    const std::string link = a.dir + "/bus";
    execl(PLUMBSIM_PATH, PLUMBSIM_PATH, "--scenario", PLUMB_SCENARIO, "--link-dir", link.c_str(),
          static_cast<char*>(nullptr));
    _exit(127);
  }
  {
    if (!wait_for_text(a.dir + "/sim.out", "\"bus\":\"bus1\"", std::chrono::seconds(20))) {
      spdlog::error("plumbsim did not start");
      kill(sim, SIGKILL);
      waitpid(sim, nullptr, 0);
      return 1;
    }
    auto rt = plumb::daemon::Runtime::start(std::move(*cfg));
    if (!rt) {
      spdlog::error("{}", rt.error().message);
      return 1;
    }
    auto& runtime = **rt;
    plumb::daemon::SocketServerOptions so;
    so.path = a.dir + "/run/plumbd.sock";
    // This process's own group reads (root or not).
    const group* g = getgrgid(getgid());
    so.read_group = g != nullptr ? g->gr_name : "root";
    so.admin_group = so.read_group;
    auto server = plumb::daemon::SocketServer::start(runtime, so);
    if (!server) {
      spdlog::error("{}", server.error().message);
      return 1;
    }
    std::atomic<bool> stop{false};
    std::thread loop([&] {
      while (!stop.load()) {
        const int t = (*server)->timeout_ms();
        pollfd p{(*server)->fd(), POLLIN, 0};
        (void)poll(&p, 1, t < 0 || t > 50 ? 50 : t);
        (*server)->service();
      }
    });
    // Polling runs throughout; wait for a live sample of every sensor (latest from memory).
    const auto ready_by = Clock::now() + std::chrono::seconds(30);
    bool ready = false;
    while (!ready && Clock::now() < ready_by) {
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
      Client c(so.path);
      const std::string r = c.call("{\"method\":\"sensors\"}\n");
      ready = !r.empty() && r.find("\"latest_utc_ns\":null") == std::string::npos;
    }
    if (!ready) spdlog::warn("not every sensor has a live sample: latest may read storage");

    const std::int64_t to = plumb::utc_ns();
    const std::int64_t from = to - static_cast<std::int64_t>(a.days) * 86400 * plumb::kNsPerS;
    const auto status = [](int, int) { return std::string("{\"id\":1,\"method\":\"status\"}\n"); };
    const auto latest = [](int, int) { return std::string("{\"id\":1,\"method\":\"latest\"}\n"); };
    const auto history = [&](int c, int i) {
      const auto& s = sensors[static_cast<std::size_t>(c + i) % sensors.size()];
      return fmt::format(
          "{{\"id\":1,\"method\":\"history\",\"params\":{{\"sensor\":\"{}\",\"from_utc_ns\":{},"
          "\"to_utc_ns\":{},\"points\":1000}}}}\n",
          s, from, to);
    };
    (void)run_case(so.path, 1, 20, status);  // warm-up: connections, page cache
    (void)run_case(so.path, 1, 5, history);
    const Stats base = run_case(so.path, 1, a.requests, status);
    const double base_p50 = percentile(base.ms, 0.5);
    fmt::print(
        "| request | clients | p50 ms | p99 ms | p50 / baseline | p99 / baseline | busy | failed "
        "|\n");
    fmt::print("|---|---|---|---|---|---|---|---|\n");
    auto row = [&](const char* name, int clients, const Stats& s) {
      const double p50 = percentile(s.ms, 0.5), p99 = percentile(s.ms, 0.99);
      fmt::print("| {} | {} | {:.3f} | {:.3f} | {:.1f} | {:.1f} | {} | {} |\n", name, clients, p50,
                 p99, p50 / base_p50, p99 / base_p50, s.busy, s.failed);
      std::fflush(stdout);
    };
    row("status (baseline)", 1, base);
    for (int clients : {1, 10, 50})
      row("latest", clients, run_case(so.path, clients, a.requests, latest));
    for (int clients : {1, 10, 50}) {
      row("history 30 d, 1000 points", clients, run_case(so.path, clients, a.requests, history));
    }
    // The point of the worker lanes: `latest` from one client while others keep the read
    // lane busy with histories.
    for (int hist_clients : {10, 50}) {
      std::atomic<bool> loaded{true};
      std::thread background([&] {
        while (loaded.load()) (void)run_case(so.path, hist_clients, 20, history);
      });
      std::this_thread::sleep_for(std::chrono::milliseconds(300));
      const Stats l = run_case(so.path, 1, a.requests, latest);
      loaded.store(false);
      background.join();
      const std::string name =
          fmt::format("latest, while {} clients ask for histories", hist_clients);
      row(name.c_str(), 1, l);
    }
    // The baseline again: how much the machine's load moved during the run.
    row("status (baseline, again at the end)", 1, run_case(so.path, 1, a.requests, status));
    const auto h = runtime.health();
    fmt::print("\npolling during the run: {}\n", h.summary());
    stop.store(true);
    loop.join();
    server->reset();
    runtime.stop();
  }
  kill(sim, SIGTERM);
  waitpid(sim, nullptr, 0);
  return 0;
}
