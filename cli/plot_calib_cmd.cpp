// SPDX-License-Identifier: Apache-2.0
// plumbctl plot calib --session ID | --file F (docs/plots.md "plot calib"): the per-position
// differences geodetic - measured and the residuals of both calibration models, against the
// measured tilt of the other axis, where a mounting yaw shows as a slope (docs/plots.md).
//
// The numbers are the model library's (model::estimate_calibration, as `calib solve`); this
// file only lays them out. --file reads the sessions CSV of `calib solve FILE`; --session
// asks plumbd for the session's sensor (calib.session.show) and its pairs (calib.solve).
#include <fmt/format.h>

#include <CLI/CLI.hpp>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "commands.hpp"
#include "daemon_call.hpp"
#include "plot_output.hpp"
#include "plumb/model/calibration.hpp"

namespace plumbctl {
namespace {

namespace pp = plumb::plot;
namespace pm = plumb::model;
using json = nlohmann::ordered_json;
using plumb::protocol::Method;

struct CalibPlotArgs {
  std::int64_t session = 0;
  std::string file;
  PlotOutput out;
};

// One panel: `axis` differences and residuals against the measured tilt of the other axis.
pp::Panel calib_panel(const std::vector<pm::CalibrationSession>& s, const pm::CalibrationReport& r,
                      bool pitch) {
  pp::Panel p;
  const char* axis = pitch ? "pitch" : "roll";
  const char* other = pitch ? "roll" : "pitch";
  p.title = fmt::format("{}: geodetic - measured, and the models' residuals", axis);
  p.x = {fmt::format("measured {} ({})", other, pitch ? "gamma" : "beta"),
         "deg",
         pp::AxisScale::linear,
         {},
         {},
         false};
  p.y = {fmt::format("{} difference / residual", axis), "deg", pp::AxisScale::linear, {}, {}, true};
  pp::Series diff{"difference geodetic - measured",
                  {},
                  {},
                  pp::SeriesStyle::points,
                  pp::Colour::blue,
                  pp::Symbol::circle,
                  {}};
  pp::Series add{"additive model residual", {}, {}, pp::SeriesStyle::points, pp::Colour::orange,
                 pp::Symbol::cross,         {}};
  pp::Series mnt{"mounting model residual", {}, {}, pp::SeriesStyle::points, pp::Colour::green,
                 pp::Symbol::plus,          {}};
  for (std::size_t i = 0; i < r.residuals.size() && i < s.size(); ++i) {
    const auto& q = r.residuals[i];
    const double x = pitch ? s[i].measured_roll_deg : s[i].measured_pitch_deg;
    for (auto* series : {&diff, &add, &mnt}) series->x.push_back(x);
    diff.y.push_back(pitch ? q.diff_pitch_deg : q.diff_roll_deg);
    diff.point_labels.push_back(q.id);
    add.y.push_back(pitch ? q.additive_pitch_deg : q.additive_roll_deg);
    mnt.y.push_back(pitch ? q.mounting_pitch_deg : q.mounting_roll_deg);
  }
  p.series = {diff, add, mnt};
  const auto& ax = pitch ? r.additive.pitch : r.additive.roll;
  p.notes.push_back(fmt::format("additive correction {:+.4f} deg (std {:.4f}, n {})", ax.mean_deg,
                                ax.std_deg, ax.n));
  p.notes.push_back(fmt::format("r({} difference, measured {}) = {:+.2f}", axis, other,
                                pitch ? r.additive.r_dpitch_roll : r.additive.r_droll_pitch));
  return p;
}

pp::Figure calib_figure(const std::string& source, const std::vector<pm::CalibrationSession>& s,
                        const pm::CalibrationReport& r) {
  const auto& m = r.mounting;
  pp::Figure f;
  f.columns = 2;
  const std::string yaw = m.yaw_estimable
                              ? fmt::format("mounting yaw {:+.3f} +/- {:.3f} deg, p = {:.4f} ({})",
                                            *m.yaw_deg, *m.yaw_se_deg, *m.yaw_p_value,
                                            m.yaw_significant ? "significant" : "not significant")
                              : "mounting yaw not estimable";
  f.title = fmt::format("calibration {} ({} positions): recommended model {}", source, s.size(),
                        pm::to_string(r.recommended));
  f.panels = {calib_panel(s, r, true), calib_panel(s, r, false)};
  for (auto& p : f.panels) p.notes.insert(p.notes.begin(), yaw);
  if (!m.yaw_estimable) f.panels[0].notes.push_back(m.yaw_not_estimable_reason);
  return f;
}

int run_calib(const CalibPlotArgs& a) {
  if ((a.session > 0) == !a.file.empty()) {
    fmt::print(stderr,
               "plumbctl: plot calib: give --session ID (plumbd) or --file F (the "
               "sessions CSV of calib solve)\n");
    return kExitUsage;
  }
  std::vector<pm::CalibrationSession> sessions;
  std::string source;
  if (!a.file.empty()) {
    auto s = load_calibration_sessions(a.file);
    if (!s) {
      fmt::print(stderr, "plumbctl: plot calib: {}\n", s.error().message);
      return kExitInput;
    }
    sessions = std::move(*s);
    source = a.file;
  } else {
    json show, solve;
    if (int e =
            daemon_call(a.out.socket, Method::calib_session_show, {{"session", a.session}}, &show);
        e != 0)
      return e;
    const std::string sensor = show.value("sensor", "");
    const json p = {{"sensor", sensor}, {"sessions", {a.session}}};
    if (int e = daemon_call(a.out.socket, Method::calib_solve, p, &solve); e != 0) return e;
    sessions = sessions_from_pairs(solve["pairs"]);
    source = fmt::format("session {} of {}", a.session, sensor);
  }
  if (sessions.size() < 2) {
    fmt::print(stderr, "plumbctl: plot calib: {}: {} position(s): a calibration needs at least 2\n",
               source, sessions.size());
    return kExitCompute;
  }
  auto report = pm::estimate_calibration(sessions, pm::EstimatorOptions{});
  if (!report) {
    fmt::print(stderr, "plumbctl: plot calib: {}: {}\n", source, report.error().message);
    return report.error().code == plumb::Errc::invalid_argument ? kExitInput : kExitCompute;
  }
  return emit_figure(calib_figure(source, sessions, *report), a.out);
}

}  // namespace

void register_plot_calib(CLI::App* plot, int* exit_code) {
  auto ca = std::make_shared<CalibPlotArgs>();
  CLI::App* calib = plot->add_subcommand(
      "calib",
      "per-position differences and both models' residuals against measured tilt\n"
      "  e.g. plumbctl plot calib --session 4 -o calib4.png");
  calib->add_option("--session", ca->session, "a calibration session on plumbd")
      ->check(CLI::PositiveNumber);
  calib->add_option("--file", ca->file, "the sessions CSV that calib solve FILE reads (offline)");
  add_plot_output_options(calib, ca->out, true);
  calib->callback([ca, exit_code] { *exit_code = run_calib(*ca); });
}

}  // namespace plumbctl
