// SPDX-License-Identifier: Apache-2.0
// Field calibration session computation (field_session.hpp; rules in docs/calibration.md).
#include "plumb/model/field_session.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <set>

#include "field_session_internal.hpp"
#include "plumb/model/attitude.hpp"
#include "plumb/model/precision.hpp"
#include "plumb/model/rigid_fit.hpp"
#include "plumb/reading.hpp"
#include "plumb/units.hpp"

namespace plumb::model {
namespace fs {

std::string fmt_fixed(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// Signed difference a - b of two directions, in (-180, 180].
double angle_diff_deg(double a, double b) {
  double d = std::fmod(a - b, 360.0);
  if (d > 180.0) d -= 360.0;
  if (d <= -180.0) d += 360.0;
  return d;
}

void add_flag(PositionRow* row, PositionFlag f, std::string msg) {
  for (const auto& n : row->flags)
    if (n.flag == f) return;  // one note per flag
  row->flags.push_back({f, std::move(msg)});
}

}  // namespace fs

namespace {

using namespace fs;

SpreadCheck check_spread(const std::vector<PositionRow>& rows, const FieldSessionOptions& opt) {
  SpreadCheck c;
  std::vector<const PositionRow*> use;
  for (const auto& r : rows)
    if (r.usable()) use.push_back(&r);
  double sg2 = 0;
  for (const auto* r : use)
    sg2 += 0.5 * (r->geodetic_pitch_sigma_deg * r->geodetic_pitch_sigma_deg +
                  r->geodetic_roll_sigma_deg * r->geodetic_roll_sigma_deg);
  if (!use.empty()) sg2 /= static_cast<double>(use.size());
  c.noise_deg = std::sqrt(sg2 + opt.sensor_noise_deg * opt.sensor_noise_deg);
  c.required_min_deg = opt.spread_factor * c.noise_deg;
  if (use.size() >= 2) {
    Eigen::Vector2d m = Eigen::Vector2d::Zero();
    for (const auto* r : use) m += Eigen::Vector2d(r->measured_pitch_deg, r->measured_roll_deg);
    m /= static_cast<double>(use.size());
    Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
    for (const auto* r : use) {
      const Eigen::Vector2d d = Eigen::Vector2d(r->measured_pitch_deg, r->measured_roll_deg) - m;
      cov += d * d.transpose();
    }
    cov /= static_cast<double>(use.size());  // as the estimator (calibration.cpp)
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);
    c.spread_min_deg = std::sqrt(std::max(0.0, eig.eigenvalues()(0)));
    c.spread_max_deg = std::sqrt(std::max(0.0, eig.eigenvalues()(1)));
  }
  const std::string need = "separating the yaw from the offsets needs a spread above " +
                           fmt_fixed(c.required_min_deg, 4) + " deg in every direction (" +
                           fmt_fixed(opt.spread_factor, 0) + " x the per-position noise " +
                           fmt_fixed(c.noise_deg, 4) +
                           " deg from the geodetic sigma and the sensor noise class)";
  if (use.size() < 3) {
    c.ok = false;
    c.message =
        std::to_string(use.size()) + " usable position(s): the yaw needs at least 3; " + need;
  } else if (!(c.spread_min_deg > c.required_min_deg)) {
    c.ok = false;
    c.message = "tilt spread " + fmt_fixed(c.spread_min_deg, 4) + " deg in the least-spread " +
                "direction (" + fmt_fixed(c.spread_max_deg, 4) + " deg in the other): " + need +
                "; tilt the platform in more directions";
  } else {
    c.ok = true;
    c.message = "tilt spread " + fmt_fixed(c.spread_min_deg, 4) + " / " +
                fmt_fixed(c.spread_max_deg, 4) + " deg, above the required " +
                fmt_fixed(c.required_min_deg, 4) + " deg";
  }
  return c;
}

Status validate(std::span<const std::int64_t> marks, const FieldSessionOptions& o) {
  if (marks.empty()) return fail(Errc::invalid_argument, "the session has no marks");
  for (std::size_t i = 1; i < marks.size(); ++i)
    if (marks[i] <= marks[i - 1])
      return fail(Errc::invalid_argument,
                  "marks are not increasing (mark " + std::to_string(i + 1) + ")");
  auto pos = [](double v) { return std::isfinite(v) && v > 0; };
  if (!pos(o.window_s)) return fail(Errc::invalid_argument, "window_s must be > 0");
  if (!pos(o.movement_k)) return fail(Errc::invalid_argument, "movement_k must be > 0");
  if (!pos(o.sensor_noise_deg)) return fail(Errc::invalid_argument, "sensor_noise_deg must be > 0");
  if (!pos(o.max_sigma_deg)) return fail(Errc::invalid_argument, "max_sigma_deg must be > 0");
  if (!pos(o.agreement_k)) return fail(Errc::invalid_argument, "agreement_k must be > 0");
  if (!pos(o.group_gap_s)) return fail(Errc::invalid_argument, "group_gap_s must be > 0");
  if (!pos(o.mark_tolerance_s)) return fail(Errc::invalid_argument, "mark_tolerance_s must be > 0");
  if (!pos(o.spread_factor)) return fail(Errc::invalid_argument, "spread_factor must be > 0");
  if (auto p = validate_precision(o.precision); !p)
    return fail(Errc::invalid_argument, p.error().message);
  return {};
}

}  // namespace

Result<FieldSessionTable> compute_field_session(std::string_view file_bytes,
                                                std::string_view file_name,
                                                ObservationFormat format,
                                                std::span<const std::int64_t> marks_utc_ns,
                                                std::span<const SessionReading> readings,
                                                const FieldSessionOptions& options) {
  auto f = parse_observation_file(file_bytes, file_name, format);
  if (!f) return unexpected(f.error());
  return compute_field_session(*f, marks_utc_ns, readings, options);
}

Result<FieldSessionTable> compute_field_session(const ObservationFile& file,
                                                std::span<const std::int64_t> marks,
                                                std::span<const SessionReading> readings,
                                                const FieldSessionOptions& opt) {
  if (auto v = validate(marks, opt); !v) return unexpected(v.error());
  if (file.observations.empty())
    return fail(Errc::invalid_argument, "the file holds no polar observation");
  if (opt.layout) {
    auto lv = validate_layout(*opt.layout);
    if (!lv) return fail(Errc::invalid_argument, "layout: " + lv.error().message);
  }
  FieldSessionTable t;
  t.format = file.format;
  t.file_warnings = file.warnings;
  std::vector<Group> groups;
  const std::size_t m = marks.size();
  if (file.times_in_file) {
    t.grouping = GroupingRule::file_times;
    for (std::size_t i = 1; i < file.observations.size(); ++i)
      if (*file.observations[i].utc_ns < *file.observations[i - 1].utc_ns)
        return fail(Errc::invalid_argument, "block times go backwards at line " +
                                                std::to_string(file.observations[i].line) +
                                                ": the file cannot be grouped by its times");
    groups = group_by_times(file, opt.group_gap_s);
    if (groups.size() != m)
      return fail(
          Errc::invalid_argument,
          "the file has " + std::to_string(groups.size()) +
              " groups by its block times (a gap of more than " +
              fmt_fixed(opt.group_gap_s, opt.group_gap_s == std::round(opt.group_gap_s) ? 0 : 1) +
              " s or a new setup starts a group), the " + "session has " + std::to_string(m) +
              " marks: they must match one to one (docs/calibration.md \"Grouping\")");
    std::vector<double> offsets;
    for (std::size_t i = 0; i < m; ++i) {
      double mean = 0;
      for (const auto* o : groups[i].obs)
        mean += static_cast<double>(*o->utc_ns - groups[i].obs.front()->utc_ns.value());
      mean /= static_cast<double>(groups[i].obs.size());
      offsets.push_back(
          (static_cast<double>(groups[i].obs.front()->utc_ns.value() - marks[i]) + mean) / kNsPerS);
    }
    t.clock_offset_s = median(offsets);
    t.grouping_note =
        std::to_string(m) + " groups from the file's block times (gap > " +
        fmt_fixed(opt.group_gap_s, opt.group_gap_s == std::round(opt.group_gap_s) ? 0 : 1) +
        " s or a new setup), matched to the " + std::to_string(m) +
        " marks in order; file clock - mark = " + fmt_fixed(*t.clock_offset_s, 1) + " s (median)";
  } else {
    t.grouping = GroupingRule::marks;
    groups = group_by_cycle(file);
    if (groups.size() != m)
      return fail(
          Errc::invalid_argument,
          "the file has no block times; grouped by its pointing sequence (a new "
          "position starts at a face-I pointing of " +
              file.observations.front().point + " after other prisms, or at a new setup) it has " +
              std::to_string(groups.size()) + " groups, the session has " + std::to_string(m) +
              " marks: they must match one to one (docs/calibration.md \"Grouping\")");
    t.grouping_note = std::to_string(m) + " groups from the pointing sequence (the file has no " +
                      "block times), matched to the " + std::to_string(m) +
                      " marks in order; the marks give each position's time";
  }

  for (std::size_t i = 0; i < m; ++i) {
    PositionRow row;
    row.index = i;
    row.id = std::to_string(i + 1);
    row.mark_utc_ns = marks[i];
    const Group& g = groups[i];
    row.n_observations = g.obs.size();
    row.first_line = g.obs.front()->line;
    row.last_line = g.obs.back()->line;
    if (t.grouping == GroupingRule::file_times) {
      double mean = 0;
      for (const auto* o : g.obs)
        mean += static_cast<double>(*o->utc_ns - g.obs.front()->utc_ns.value());
      mean /= static_cast<double>(g.obs.size());
      row.file_time_utc_ns = g.obs.front()->utc_ns.value() + std::llround(mean);
      const double resid =
          static_cast<double>(*row.file_time_utc_ns - marks[i]) / kNsPerS - *t.clock_offset_s;
      if (std::fabs(resid) > opt.mark_tolerance_s)
        add_flag(&row, PositionFlag::unmatched_group,
                 "file lines " + std::to_string(row.first_line) + "-" +
                     std::to_string(row.last_line) + ": group time differs from mark " + row.id +
                     " by " + fmt_fixed(resid, 0) + " s after the clock offset (limit " +
                     fmt_fixed(opt.mark_tolerance_s, 0) + " s): it matches no mark");
    }
    check_agreement(g, opt, &row);
    compute_geodetic(g, opt, &row);
    compute_measured(readings, opt, &row);
    t.positions.push_back(std::move(row));
  }
  t.spread = check_spread(t.positions, opt);
  return t;
}

}  // namespace plumb::model
