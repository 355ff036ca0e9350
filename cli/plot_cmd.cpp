// SPDX-License-Identifier: Apache-2.0
// plumbctl plot: figures from plumbd's data (docs/plots.md).
//
//   plumbctl plot history SENSOR [--from T] [--to T] [--raw] [--points N] [-o FILE]
//   plumbctl plot tower [--since TIME|reference] [--frame ne|tower] [--limit-ratio R] [-o FILE]
//   plumbctl plot calib --session ID | --file F [-o FILE]          (plot_calib_cmd.cpp)
//
// This file turns the daemon's replies (history, events, tower; docs/protocol.md) into the
// plot data model (plot/include/plumb/plot/figure.hpp); plumb::plot draws it. -o FILE.png or
// FILE.svg writes a file with PLplot, otherwise a text chart goes to stdout.
#include <fmt/format.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include "commands.hpp"
#include "daemon_call.hpp"
#include "daemon_client.hpp"
#include "history_gaps.hpp"
#include "plot_output.hpp"
#include "plumb/plot/plplot_backend.hpp"
#include "plumb/plot/text_chart.hpp"
#include "plumb/time.hpp"
#include "time_args.hpp"

namespace plumbctl {
namespace {

namespace pp = plumb::plot;
using json = nlohmann::ordered_json;
using plumb::protocol::Method;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kMmPerM = 1000.0;

// o[key], or null when o is not an object or has no such key (never inserts).
const json& at(const json& o, const std::string& key) {
  static const json kNullJson;
  if (!o.is_object()) return kNullJson;
  const auto it = o.find(key);
  return it == o.end() ? kNullJson : *it;
}

double seconds(const json& utc_ns) {
  return utc_ns.is_number() ? static_cast<double>(utc_ns.get<std::int64_t>()) / 1e9 : kNaN;
}
double number(const json& v) { return v.is_number() ? v.get<double>() : kNaN; }
std::string text_of(const json& v) { return v.is_string() ? v.get<std::string>() : v.dump(); }

// ---- history

// plot history's options: the span as for plumbctl history (time_args.hpp) and the output.
struct HistoryPlotArgs {
  HistoryArgs span;
  PlotOutput out;
};

// Event markers from an events reply: sensor state changes (detail "FROM -> TO: reason")
// and calibration activations/rollbacks (docs/storage.md, events).
std::vector<pp::Marker> event_markers(const json& events) {
  std::vector<pp::Marker> m;
  for (const auto& e : events) {
    const std::string kind = e.value("kind", "");
    const std::string detail = e.value("detail", "");
    const double t = seconds(at(e, "utc_ns"));
    if (kind == "sensor_state") {
      const auto arrow = detail.find(" -> ");
      if (arrow == std::string::npos) continue;  // power cycles, rebaselines: not a state
      const std::string to = detail.substr(arrow + 4, detail.find(':', arrow) - arrow - 4);
      m.push_back({t, to == "ok" ? pp::MarkerKind::recovery : pp::MarkerKind::fault, to});
    } else if (kind == "calibration_change") {
      for (const char* what : {"activated calibration ", "rolled back to calibration "}) {
        if (detail.rfind(what, 0) != 0) continue;
        const std::string id =
            detail.substr(std::string(what).size(),
                          detail.find(' ', std::string(what).size()) - std::string(what).size());
        m.push_back(
            {t, pp::MarkerKind::calibration, (what[0] == 'a' ? "calib " : "rollback to ") + id});
      }
    }
  }
  return m;
}

pp::Panel history_panel(const json& r, const HistoryArgs& a, const std::string& axis,
                        const std::vector<pp::Marker>& markers) {
  pp::Panel p;
  const std::string key = a.raw ? axis : axis + "t";
  p.title =
      a.raw ? fmt::format("{}: raw device axis {} (before mapping and calibration)", a.sensor, axis)
            : fmt::format("{}: corrected tilt {}_T (tower frame, + end up)", a.sensor, axis);
  p.x = {"time", "", pp::AxisScale::time_utc_s, {}, {}, false};
  p.y = {a.raw ? axis : axis + "_T", "deg", pp::AxisScale::linear, {}, {}, false};
  pp::Series mean{"bucket mean", {}, {}, pp::SeriesStyle::line, pp::Colour::blue, {}, {}};
  pp::Band band{"bucket min..max", {}, {}, {}, pp::Colour::blue};
  const double step_s = static_cast<double>(r.value("step_ns", std::int64_t{0})) / 1e9;
  std::vector<double> times_s;
  for (const auto& q : at(r, "points")) times_s.push_back(seconds(at(q, "utc_ns")));
  const double gap_s = history_gap_limit_s(times_s, step_s);
  double last_t = kNaN;
  for (const auto& q : at(r, "points")) {
    const double t = seconds(at(q, "utc_ns"));
    if (gap_s > 0 && t - last_t > gap_s) {
      for (auto* v : {&mean.x, &mean.y, &band.x, &band.lo, &band.hi}) v->push_back(kNaN);
    }
    last_t = t;
    mean.x.push_back(t);
    mean.y.push_back(number(at(q, key + "_deg")));
    band.x.push_back(t);
    band.lo.push_back(number(at(q, key + "_min_deg")));
    band.hi.push_back(number(at(q, key + "_max_deg")));
  }
  p.bands.push_back(std::move(band));
  p.series.push_back(std::move(mean));
  p.markers = markers;
  return p;
}

int run_history(const HistoryPlotArgs& h) {
  const HistoryArgs& a = h.span;
  std::int64_t from = 0, to = 0;
  if (!parse_span(a.from, a.to, "plot history: ", from, to)) return kExitUsage;
  json r, ev;
  if (int e = daemon_call(h.out.socket, Method::history, history_params(a, from, to), &r); e != 0)
    return e;
  const json ep = {{"sensor", a.sensor},
                   {"from_utc_ns", from},
                   {"to_utc_ns", to},
                   {"kinds", {"sensor_state", "calibration_change"}},
                   {"limit", 10000}};
  if (int e = daemon_call(h.out.socket, Method::events, ep, &ev); e != 0) return e;
  if (r["points"].empty()) {
    fmt::print(stderr, "plumbctl: plot history: plumbd has no {} values of {} from {} to {}\n",
               a.raw ? "raw" : "corrected", a.sensor, format_utc_iso(from), format_utc_iso(to));
    return kExitCompute;
  }
  const auto markers = event_markers(ev["events"]);
  pp::Figure f;
  f.title = fmt::format("plumb history of {}: {} to {} UTC ({} points, {:.3g} s buckets from {})",
                        a.sensor, pp::format_utc_minutes(seconds(json(from)), false),
                        pp::format_utc_minutes(seconds(json(to)), false), r["points"].size(),
                        static_cast<double>(r.value("step_ns", std::int64_t{0})) / 1e9,
                        r.value("source", "?"));
  f.panels.push_back(history_panel(r, a, "x", markers));
  f.panels.push_back(history_panel(r, a, "y", markers));
  if (ev.contains("storage_error"))
    f.panels[0].notes.push_back("stored events unavailable: " + ev.value("storage_error", ""));
  return emit_figure(std::move(f), h.out);
}

// ---- tower

struct TowerPlotArgs {
  std::string since;  // "", "reference" or a time
  std::string frame = "ne";
  std::optional<double> limit_ratio;
  PlotOutput out;
};

int run_tower(const TowerPlotArgs& a) {
  json p = json::object();
  if (!a.since.empty() && !since_param(a.since, "plot tower: ", p)) return kExitUsage;
  json r;
  if (int e = daemon_call(a.out.socket, Method::tower, p, &r); e != 0) return e;
  if (!r["height_m"].is_number()) {
    fmt::print(stderr,
               "plumbctl: plot tower: plumbd's tower reply has no height_m (an older "
               "plumbd?): cannot place the top\n");
    return kExitInternal;
  }
  const double height_m = r["height_m"].get<double>();
  const bool change = !a.since.empty();
  const json& levels = change ? r["change"]["levels"] : r["levels"];
  const json& top = change ? r["change"]["top"] : r["top"];
  const bool ne = a.frame == "ne";
  const char* ka = ne ? "dn_m" : "dx_t_m";  // the plan view's vertical axis
  const char* kb = ne ? "de_m" : "dy_t_m";  // its horizontal axis
  const std::string na = ne ? "north d_N" : "d_x_T", nb = ne ? "east d_E" : "d_y_T";
  const std::string what = change ? "displacement change" : "displacement";

  pp::Series sa{
      na,      {0.0}, {0.0}, pp::SeriesStyle::line_points, pp::Colour::blue, pp::Symbol::circle,
      {"base"}};
  pp::Series sb{
      nb, {0.0}, {0.0}, pp::SeriesStyle::line_points, pp::Colour::orange, pp::Symbol::cross, {}};
  pp::Series plan{
      "tower axis, base to top", {0.0},   {0.0}, pp::SeriesStyle::line_points, pp::Colour::purple,
      pp::Symbol::circle,        {"base"}};
  auto add = [&](const json& d, double h, const std::string& name) {
    const double va = number(at(d, ka)) * kMmPerM, vb = number(at(d, kb)) * kMmPerM;
    sa.x.push_back(va);
    sa.y.push_back(h);
    sa.point_labels.push_back(name);
    sb.x.push_back(vb);
    sb.y.push_back(h);
    plan.x.push_back(vb);
    plan.y.push_back(va);
    plan.point_labels.push_back(name);
  };
  for (std::size_t k = 0; k < levels.size(); ++k)
    add(at(levels[k], "displacement"), number(at(levels[k], "height_m")),
        text_of(at(levels[k], "level")));
  add(top, height_m, "top");

  pp::Panel profile;
  profile.title = what + " against height";
  profile.x = {what, "mm", pp::AxisScale::linear, {}, {}, true};
  profile.y = {"height above the base", "m", pp::AxisScale::linear, 0.0, {}, true};
  profile.series = {sa, sb};
  pp::Panel view;
  view.title = fmt::format("plan view, {} plane (seen from above)", ne ? "N/E" : "x_T/y_T");
  view.x = {nb, "mm", pp::AxisScale::linear, {}, {}, true};
  view.y = {na, "mm", pp::AxisScale::linear, {}, {}, true};
  view.equal_scale = true;
  view.series = {plan};
  if (a.limit_ratio) {
    // Plumbness limit: |d(h)| <= ratio * h (TIA-222: 0.25 % of the height; docs/plots.md).
    const double r_mm = *a.limit_ratio * height_m * kMmPerM;
    const std::string name = fmt::format("limit {:g} % of height", *a.limit_ratio * 100.0);
    profile.series.push_back({name,
                              {-r_mm, 0.0, r_mm},
                              {height_m, 0.0, height_m},
                              pp::SeriesStyle::dashed,
                              pp::Colour::red,
                              pp::Symbol::circle,
                              {}});
    pp::Series circle{name + " at the top", {}, {}, pp::SeriesStyle::dashed, pp::Colour::red,
                      pp::Symbol::circle,   {}};
    for (int i = 0; i <= 72; ++i) {
      const double t = 2.0 * std::numbers::pi * i / 72.0;
      circle.x.push_back(r_mm * std::sin(t));
      circle.y.push_back(r_mm * std::cos(t));
    }
    view.series.push_back(std::move(circle));
  }
  const double ta = number(at(top, ka)) * kMmPerM, tb = number(at(top, kb)) * kMmPerM;
  view.notes.push_back(fmt::format("top at {:.0f} m: {} {:+.1f} mm, {} {:+.1f} mm, |d| {:.1f} mm",
                                   height_m, na, ta, nb, tb, std::hypot(ta, tb)));
  profile.notes.push_back(fmt::format("base {}, bracket offset {}", r.value("base", "?"),
                                      r.value("bracket_offset", "?")));

  pp::Figure f;
  f.columns = 2;
  const std::string when = pp::format_utc_minutes(seconds(r["utc_ns"]), false);
  if (change) {
    const json& s = r["since"];
    const json& id = at(s, "reference_id");
    f.title =
        fmt::format("tower {}: change at {} UTC since {} (epoch {} UTC)", text_of(r["tower"]), when,
                    id.is_number() ? "reference " + id.dump() : std::string("the stored values"),
                    pp::format_utc_minutes(seconds(at(s, "epoch_utc_ns")), false));
  } else {
    f.title = fmt::format("tower {}: displacement at {} UTC", text_of(r["tower"]), when);
  }
  f.panels = {profile, view};
  return emit_figure(std::move(f), a.out);
}

}  // namespace

void add_plot_output_options(CLI::App* cmd, PlotOutput& out, bool with_socket) {
  cmd->add_option("-o,--output", out.file,
                  "write FILE.png or FILE.svg (PLplot); default: a text chart on stdout");
  cmd->add_option("--size", out.size, "file size WIDTHxHEIGHT in pixels (default 1000x700)");
  if (with_socket)
    cmd->add_option("--socket", out.socket,
                    "plumbd's socket (default $PLUMB_SOCKET or /run/plumb/plumbd.sock)");
}

int emit_figure(pp::Figure figure, const PlotOutput& out) {
  if (out.file.empty()) {
    const std::string chart = pp::render_text(figure, pp::terminal_columns(STDOUT_FILENO));
    std::fwrite(chart.data(), 1, chart.size(), stdout);
    return kExitOk;
  }
  int w = 0, h = 0;
  char tail = '\0';
  if (std::sscanf(out.size.c_str(), "%dx%d%c", &w, &h, &tail) != 2) {
    fmt::print(stderr,
               "plumbctl: --size: expected WIDTHxHEIGHT in pixels, e.g. 1000x700, got '{}'\n",
               out.size);
    return kExitUsage;
  }
  figure.width_px = w;
  figure.height_px = h;
  auto r = pp::render_file(figure, out.file);
  if (!r) {
    fmt::print(stderr, "plumbctl: plot: {}\n", r.error().message);
    switch (r.error().code) {
      case plumb::Errc::invalid_argument:
        return kExitUsage;
      case plumb::Errc::unsupported:
        return kExitUnavailable;
      default:
        return kExitInput;
    }
  }
  const auto format = pp::format_for_path(out.file);
  fmt::print("{}: {} {}x{} px\n", out.file, format == pp::FileFormat::png ? "PNG" : "SVG", w, h);
  return kExitOk;
}

void register_plot(CLI::App& app, int* exit_code) {
  CLI::App* plot =
      app.add_subcommand("plot",
                         "figures from plumbd's data: -o FILE.png|FILE.svg, or a text chart\n"
                         "  e.g. plumbctl plot history L1-wit --from -6h -o l1.png");
  plot->require_subcommand(1);
  plot->footer(
      "docs/plots.md says what each figure shows. Exit codes: 0 ok, 2 usage, 3 file "
      "unreadable or unwritable, 4 nothing to plot, 5 plumbd unavailable or PLplot "
      "device missing, 6 permission denied, 70 internal.");

  auto ha = std::make_shared<HistoryPlotArgs>();
  CLI::App* hist =
      plot->add_subcommand("history",
                           "a sensor's tilt against time: bucket means, min/max band, events\n"
                           "  e.g. plumbctl plot history L1-wit --from -6h -o l1.png");
  hist->add_option("SENSOR", ha->span.sensor, "sensor id")->required();
  hist->add_option("--from", ha->span.from, "start (forms as for history; default -1d)");
  hist->add_option("--to", ha->span.to, "end (default now)");
  hist->add_option("--points", ha->span.points, "about this many buckets (default 1000)")
      ->check(CLI::Range(1, 100000));
  hist->add_flag("--raw", ha->span.raw, "raw device axes x/y instead of corrected x_T/y_T");
  add_plot_output_options(hist, ha->out, true);
  hist->footer(
      "Each panel: the bucket means as a line, broken where the sensor was silent; the "
      "buckets' min..max as a band behind it (in a file a shaded area; in the text chart the "
      "cells it covers shaded \u2591, legend \u2591\u2591); calibration changes, sensor faults and "
      "recoveries as markers (C, F, R in the text chart).\n" +
      hist->get_footer());
  hist->callback([ha, exit_code] { *exit_code = run_history(*ha); });

  auto ta = std::make_shared<TowerPlotArgs>();
  CLI::App* tower =
      plot->add_subcommand("tower",
                           "the tower's profile: displacement against height, and the plan view\n"
                           "  e.g. plumbctl plot tower --limit-ratio 0.0025 -o tower.svg");
  tower->add_option("--since", ta->since,
                    "the change since TIME (forms as for history) or since the stored reference");
  tower->add_option("--frame", ta->frame, "ne (north/east, default) or tower (x_T/y_T)")
      ->check(CLI::IsMember({"ne", "tower"}));
  tower
      ->add_option("--limit-ratio", ta->limit_ratio,
                   "draw the plumbness limit |d| <= R x height (TIA-222: 0.0025)")
      ->check(CLI::Range(1e-6, 0.1));
  add_plot_output_options(tower, ta->out, true);
  tower->callback([ta, exit_code] { *exit_code = run_tower(*ta); });

  register_plot_calib(plot, exit_code);
}

}  // namespace plumbctl
