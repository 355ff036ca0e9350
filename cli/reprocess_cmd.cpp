// SPDX-License-Identifier: Apache-2.0
// plumbctl calib reprocess-status, and following a reprocess job (calib apply
// --reprocess-from): background re-correction of stored samples (docs/protocol.md
// "calib.reprocess.status").
#include <fmt/format.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>

#include "commands.hpp"
#include "daemon_call.hpp"
#include "daemon_commands.hpp"
#include "time_args.hpp"

namespace plumbctl {
namespace {

using json = nlohmann::ordered_json;
using plumb::protocol::Method;

void print_job_progress(const json& j, bool terminal) {
  const double f = j.value("fraction", 0.0);
  if (!terminal) {
    fmt::print("{}\n", j.dump());
    std::fflush(stdout);
    return;
  }
  const int width = 40;
  const int filled = static_cast<int>(std::lround(f * width));
  fmt::print("\rreprocess job {} [{}{}] {:5.1f}% {}/{} {}", j.value("job", 0),
             std::string(static_cast<std::size_t>(filled), '#'),
             std::string(static_cast<std::size_t>(width - filled), '.'), f * 100.0,
             j.value("done", 0), j.value("total", 0), j.value("state", ""));
  std::fflush(stdout);
}

}  // namespace

// Polls calib.reprocess.status until the job is done or failed: a bar on a terminal, one
// JSON object per line otherwise.
int follow_reprocess(const DaemonArgs& c, std::int64_t job_id) {
  const bool terminal = isatty(STDOUT_FILENO) != 0 && !c.json;
  for (;;) {
    json r;
    if (int e = call_daemon(c, Method::calib_reprocess_status, json::object(), &r); e != 0)
      return e;
    const json* job = nullptr;
    for (const auto& j : r["jobs"]) {
      if (j.value("job", 0) == job_id) job = &j;
    }
    if (job == nullptr) {
      fmt::print(stderr, "plumbctl: reprocess job {} not found\n", job_id);
      return kExitUsage;
    }
    print_job_progress(*job, terminal);
    const std::string state = job->value("state", "");
    if (state == "done" || state == "failed") {
      if (terminal) fmt::print("\n");
      if (state == "failed") {
        fmt::print(stderr, "plumbctl: reprocess job {} failed: {}\n", job_id,
                   job->value("error", ""));
        return kExitUnavailable;
      }
      return kExitOk;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
}

namespace {

struct ReprocessStatusArgs {
  std::string sensor;
  bool follow = false;
};

int run_reprocess_status(const DaemonArgs& c, const ReprocessStatusArgs& a) {
  json p = json::object();
  if (!a.sensor.empty()) p["sensor"] = a.sensor;
  json r;
  if (int e = call_daemon(c, Method::calib_reprocess_status, p, &r); e != 0) return e;
  if (a.follow) {
    std::int64_t last = 0;
    for (const auto& j : r["jobs"]) last = j.value("job", std::int64_t{0});
    if (last == 0) {
      fmt::print("no reprocess job\n");
      return kExitOk;
    }
    return follow_reprocess(c, last);
  }
  if (c.json) {
    print_json(r);
    return kExitOk;
  }
  fmt::print("{:>4} {:<14} {:>6} {:<8} {:>7} {:>10} {:>10}  {:<20}  {}\n", "JOB", "SENSOR", "CALIB",
             "STATE", "DONE%", "DONE", "TOTAL", time_heading("FROM"), "ERROR");
  for (const auto& j : r["jobs"]) {
    fmt::print("{:>4} {:<14} {:>6} {:<8} {:>6.1f}% {:>10} {:>10}  {:<20}  {}\n", j.value("job", 0),
               j.value("sensor", ""), j.value("calibration_id", 0), j.value("state", ""),
               j.value("fraction", 0.0) * 100.0, j.value("done", 0), j.value("total", 0),
               local_of(j["from_utc_ns"]), j.value("error", ""));
  }
  return kExitOk;
}

}  // namespace

void add_reprocess_status_command(CLI::App& calib, const DaemonGroup& g) {
  auto rsa = std::make_shared<ReprocessStatusArgs>();
  auto* reproc =
      calib.add_subcommand("reprocess-status",
                           "background re-correction jobs (calib apply --reprocess-from)\n"
                           "  e.g. plumbctl calib reprocess-status L2-jy --follow");
  reproc->add_option("SENSOR", rsa->sensor, "only this sensor");
  reproc->add_flag("--follow", rsa->follow,
                   "follow the latest job until it ends (bar or JSON lines)");
  add_daemon_options(reproc, *g.args);
  reproc->callback(
      [a = g.args, rsa, code = g.exit_code] { *code = run_reprocess_status(*a, *rsa); });
  reproc->footer(g.footer);
}

}  // namespace plumbctl
