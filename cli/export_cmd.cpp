// SPDX-License-Identifier: Apache-2.0
// plumbctl export: a sensor's stored samples, raw and corrected, as CSV or JSON lines, with
// no point limit. Pages through plumbd's "export" method with its cursor (docs/protocol.md
// "Export"), so neither the daemon nor plumbctl holds more than one page; progress goes to
// stderr when stderr is a terminal.
#include <fmt/format.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "commands.hpp"
#include "csv_out.hpp"
#include "daemon_call.hpp"
#include "daemon_client.hpp"
#include "plumb/time.hpp"
#include "plumb/time_text.hpp"
#include "time_args.hpp"

namespace plumbctl {
namespace {

using json = nlohmann::ordered_json;
using plumb::protocol::Method;

struct ExportArgs {
  std::string sensor;
  std::string from = "-1d";
  std::string to = "now";
  std::string socket;
  bool csv = false;
  bool jsonl = false;
  std::int64_t page = 2000;
};

int run_export(const ExportArgs& a) {
  std::int64_t from = 0, to = 0;
  if (!parse_span(a.from, a.to, "", from, to)) return kExitUsage;
  if (to <= from) {
    fmt::print(stderr, "plumbctl: export: --to ({}) is not after --from ({})\n",
               plumb::format_rfc3339_utc_ms(to), plumb::format_rfc3339_utc_ms(from));
    return kExitUsage;
  }
  const bool progress = ::isatty(STDERR_FILENO) == 1;
  if (!a.jsonl) fmt::print("{}", sample_csv_header());
  std::int64_t rows = 0;
  json params = {{"sensor", a.sensor}, {"from_utc_ns", from}, {"to_utc_ns", to}, {"limit", a.page}};
  for (;;) {
    json r;
    if (int e = daemon_call(a.socket, Method::export_samples, params, &r); e != 0) {
      if (progress) fmt::print(stderr, "\n");
      return e;
    }
    for (const auto& s : r["samples"]) {
      if (a.jsonl) {
        fmt::print("{}\n", s.dump());
      } else {
        fmt::print("{}", sample_csv_row(s));
      }
      ++rows;
    }
    std::fflush(stdout);
    const json& next = r["next_after_utc_ns"];
    if (progress) {
      const std::int64_t at = next.is_number_integer() ? next.get<std::int64_t>() : to;
      const double pct = 100.0 * static_cast<double>(at - from) / static_cast<double>(to - from);
      fmt::print(stderr, "\rplumbctl: export {}: {} samples, up to {} ({:.0f}%)   ", a.sensor, rows,
                 table_time(at), pct);
    }
    if (!next.is_number_integer()) break;
    params["after_utc_ns"] = next;
  }
  if (progress) fmt::print(stderr, "\n");
  return kExitOk;
}

}  // namespace

void register_export(CLI::App& app, int* exit_code) {
  auto a = std::make_shared<ExportArgs>();
  auto* cmd = app.add_subcommand(
      "export",
      "a sensor's stored samples, raw and corrected, with no point limit (plumbd)\n"
      "  e.g. plumbctl export L1-wit --from 2026-12-01 --to 2026-12-08 --csv > L1-wit.csv");
  cmd->add_option("SENSOR", a->sensor, "sensor id")->required();
  cmd->add_option("--from", a->from, "start (default -1d); TIME: " + time_forms_help());
  cmd->add_option("--to", a->to, "end, exclusive (default now)");
  auto* csv = cmd->add_flag("--csv", a->csv,
                            "CSV (the default): utc (RFC 3339 UTC, ms), utc_ns, mono_ns, boot_id, "
                            "sensor_id, raw x_deg/y_deg, corrected xt_deg/yt_deg/tilt_deg, "
                            "lean_azimuth_deg, temperature_c, quality, calibration_id");
  auto* jsonl = cmd->add_flag("--jsonl", a->jsonl, "one JSON object per sample and line");
  csv->excludes(jsonl);
  cmd->add_option("--page", a->page, "samples per request to plumbd (default 2000)")
      ->check(CLI::Range(1, 10000));
  cmd->add_option("--socket", a->socket,
                  "plumbd's socket (default $PLUMB_SOCKET or /run/plumb/plumbd.sock)");
  add_local_flag(cmd);
  cmd->footer(
      "Progress goes to stderr when it is a terminal. Exit codes: 0 ok, 2 usage or unknown "
      "sensor, 5 plumbd not running or unavailable, 6 permission denied, 70 protocol error.");
  cmd->callback([a, exit_code] { *exit_code = run_export(*a); });
}

}  // namespace plumbctl
