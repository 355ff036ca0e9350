// SPDX-License-Identifier: Apache-2.0
// plumbctl geodesy observations: every polar observation of a file, as recorded
// (model/field_session.hpp parse_observation_file; formats in docs/gsi.md and
// docs/calibration.md §7), as a table or JSON lines.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>

#include "commands.hpp"
#include "geodesy/geodesy.hpp"
#include "plumb/model/field_session.hpp"
#include "plumb/time_text.hpp"

namespace plumbctl::geodesy {
namespace {

std::string iso_utc(std::int64_t ns) { return plumb::format_rfc3339_utc_ms(ns); }

}  // namespace

int run_observations(const ObservationsArgs& a) {
  std::ifstream in(a.file, std::ios::binary);
  if (!in) {
    spdlog::error("{}: cannot open: {}", a.file, std::strerror(errno));
    return kExitInput;
  }
  std::stringstream text;
  text << in.rdbuf();
  if (in.bad()) {
    spdlog::error("{}: read error", a.file);
    return kExitInput;
  }
  const auto format = pm::observation_format_from_string(a.format);
  auto f = pm::parse_observation_file(text.str(), a.file, *format);
  if (!f) {
    spdlog::error("{}", f.error().message);
    return kExitInput;
  }
  for (const auto& w : f->warnings) {
    if (w.line > 0)
      fmt::print(stderr, "{}:{}: warning: {}\n", a.file, w.line, w.message);
    else
      fmt::print(stderr, "{}: warning: {}\n", a.file, w.message);
  }
  if (f->observations.empty()) {
    spdlog::error("{}: no polar observation in the file ({})", a.file, pm::to_string(f->format));
    return kExitInput;
  }
  if (a.json) {
    for (const auto& o : f->observations) {
      json j;
      j["line"] = o.line;
      j["point"] = o.point;
      j["hz_deg"] = o.hz_deg;
      j["v_deg"] = o.v_deg;
      j["s_m"] = o.s_m;
      j["face"] = o.face;
      if (o.utc_ns) j["time_utc"] = iso_utc(*o.utc_ns);
      j["setup"] = o.setup;
      fmt::print("{}\n", j.dump());
    }
    return kExitOk;
  }
  fmt::print("{}: {}, {} observations, {} setup(s); angles as recorded (face II not reduced)\n",
             a.file, pm::to_string(f->format), f->observations.size(), f->setups);
  fmt::print("  {:>6} {:<16} {:>14} {:>14} {:>12} {:>4} {:>5}  {}\n", "line", "point", "hz [deg]",
             "v [deg]", "s [m]", "face", "setup", "time (UTC)");
  for (const auto& o : f->observations)
    fmt::print("  {:>6} {:<16} {:>14.6f} {:>14.6f} {:>12.4f} {:>4} {:>5}  {}\n", o.line, o.point,
               o.hz_deg, o.v_deg, o.s_m, o.face, o.setup,
               o.utc_ns ? iso_utc(*o.utc_ns) : std::string("-"));
  return kExitOk;
}

}  // namespace plumbctl::geodesy
