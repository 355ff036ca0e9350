// SPDX-License-Identifier: Apache-2.0
// The input files of plumbctl geodesy: total-station observations (CSV with deg/gon/DDD.MMSS
// columns, or Leica GSI-8/16, docs/gsi.md) and prism layouts; errors name FILE:LINE:COL.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <charconv>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <sstream>

#include "commands.hpp"
#include "csv.hpp"
#include "geodesy/geodesy.hpp"
#include "plumb/model/gsi.hpp"
#include "plumb/time_text.hpp"

namespace plumbctl::geodesy {
namespace {

const char* unit_name(pm::AngleUnit u) {
  switch (u) {
    case pm::AngleUnit::deg:
      return "deg";
    case pm::AngleUnit::gon:
      return "gon";
    case pm::AngleUnit::dms:
      return "dms";
  }
  return "deg";
}

}  // namespace

std::optional<pm::AngleUnit> parse_unit(const std::string& s) {
  if (s == "deg") return pm::AngleUnit::deg;
  if (s == "gon") return pm::AngleUnit::gon;
  if (s == "dms") return pm::AngleUnit::dms;
  return std::nullopt;
}

namespace {

struct AngleColumn {
  std::size_t index = 0;
  pm::AngleUnit unit = pm::AngleUnit::deg;
};

// Finds the column of angle `base` ("hz" or "v"). With --angle-unit U: `base_U`, else `base`.
// Without it: the unit follows the suffix (`base_deg`, `base_gon`, `base_dms`); a plain `base`
// column is degrees.
plumb::Result<AngleColumn> angle_column(const CsvTable& t, const std::string& base,
                                        std::optional<pm::AngleUnit> unit) {
  if (unit) {
    const std::string suffixed = base + "_" + unit_name(*unit);
    auto k = require_column(t, {suffixed, base});
    if (!k) return plumb::unexpected(std::move(k).error());
    return AngleColumn{*k, *unit};
  }
  for (pm::AngleUnit u : {pm::AngleUnit::deg, pm::AngleUnit::gon, pm::AngleUnit::dms}) {
    if (auto k = find_column(t, base + "_" + unit_name(u))) return AngleColumn{*k, u};
  }
  if (auto k = find_column(t, base)) return AngleColumn{*k, pm::AngleUnit::deg};
  return plumb::fail(plumb::Errc::parse_error,
                     fmt::format("{}:{}: the header has no column '{}_deg', '{}_gon', '{}_dms' or "
                                 "'{}'",
                                 t.path, t.header_line, base, base, base, base));
}

// An angle cell converted to degrees, with the DDD.MMSS fields validated.
plumb::Result<double> angle_cell(const CsvTable& t, const CsvRow& row, const AngleColumn& col) {
  auto v = cell_double(t, row, col.index);
  if (!v) return v;
  if (col.unit == pm::AngleUnit::dms) {
    const double a = std::fabs(*v);
    const double deg = std::floor(a + 1e-12);
    const double rest = (a - deg) * 100.0;
    const double min = std::floor(rest + 1e-9);
    const double sec = (rest - min) * 100.0;
    if (min >= 60.0 || sec >= 60.0 + 1e-6) {
      return plumb::fail(
          plumb::Errc::parse_error,
          fmt::format("{}: column '{}': {} is not DDD.MMSS (minutes and seconds "
                      "must be < 60)",
                      cell_location(t, row, col.index), t.header[col.index], row.cells[col.index]));
    }
  }
  const double deg = pm::angle_to_deg(*v, col.unit);
  if (deg < 0.0 || deg >= 360.0) {
    return plumb::fail(
        plumb::Errc::parse_error,
        fmt::format("{}: column '{}': {} is outside [0, 360) deg (400 gon)",
                    cell_location(t, row, col.index), t.header[col.index], row.cells[col.index]));
  }
  return deg;
}

plumb::Result<std::vector<pm::Observation>> load_observations_csv(
    const std::string& path, std::optional<pm::AngleUnit> unit) {
  auto table = read_csv_file(path);
  if (!table) return plumb::unexpected(std::move(table).error());
  const CsvTable& t = *table;
  auto prism_col = require_column(t, {"prism"});
  if (!prism_col) return plumb::unexpected(std::move(prism_col).error());
  auto hz_col = angle_column(t, "hz", unit);
  if (!hz_col) return plumb::unexpected(std::move(hz_col).error());
  auto v_col = angle_column(t, "v", unit);
  if (!v_col) return plumb::unexpected(std::move(v_col).error());
  auto s_col = require_column(t, {"s_m", "s"});
  if (!s_col) return plumb::unexpected(std::move(s_col).error());
  const auto utc_ns_col = find_column(t, "utc_ns");
  const auto time_col = find_column(t, "time_utc");

  std::vector<pm::Observation> out;
  for (const CsvRow& row : t.rows) {
    pm::Observation o;
    auto prism = cell_text(t, row, *prism_col);
    if (!prism) return plumb::unexpected(std::move(prism).error());
    o.prism = *prism;
    auto hz = angle_cell(t, row, *hz_col);
    if (!hz) return plumb::unexpected(std::move(hz).error());
    auto v = angle_cell(t, row, *v_col);
    if (!v) return plumb::unexpected(std::move(v).error());
    auto s = cell_double(t, row, *s_col);
    if (!s) return plumb::unexpected(std::move(s).error());
    if (*s <= 0.0) {
      return plumb::fail(
          plumb::Errc::parse_error,
          fmt::format("{}: column '{}': slope distance must be > 0 m, got {}",
                      cell_location(t, row, *s_col), t.header[*s_col], row.cells[*s_col]));
    }
    o.hz_deg = *hz;
    o.v_deg = *v;
    o.s_m = *s;
    if (utc_ns_col && *utc_ns_col < row.cells.size() && !row.cells[*utc_ns_col].empty()) {
      const std::string& c = row.cells[*utc_ns_col];
      std::int64_t ns = 0;
      const auto [p, ec] = std::from_chars(c.data(), c.data() + c.size(), ns);
      if (ec != std::errc{} || p != c.data() + c.size()) {
        return plumb::fail(plumb::Errc::parse_error,
                           fmt::format("{}: column 'utc_ns': expected an integer, got '{}'",
                                       cell_location(t, row, *utc_ns_col), c));
      }
      o.utc_ns = ns;
    } else if (time_col && *time_col < row.cells.size() && !row.cells[*time_col].empty()) {
      const auto ns = plumb::parse_timestamp(row.cells[*time_col]);
      if (!ns) {
        return plumb::fail(plumb::Errc::parse_error,
                           fmt::format("{}: column 'time_utc': {}",
                                       cell_location(t, row, *time_col), ns.error().message));
      }
      o.utc_ns = *ns;
    }
    out.push_back(std::move(o));
  }
  if (out.empty()) {
    return plumb::fail(plumb::Errc::parse_error, fmt::format("{}: no observations", path));
  }
  return out;
}

// Observations from a file. One entry point per format: CSV today; a Leica GSI reader (model/)
// plugs in here by extension (".gsi") without touching the rest of the command.
// Leica GSI-8/16 (model/gsi.hpp, docs/gsi.md): units are read per word, so --angle-unit does not
// apply. Plain polar blocks carry no time: the observations have none, and we say so.
plumb::Result<std::vector<pm::Observation>> load_observations_gsi(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return plumb::fail(plumb::Errc::io_error, fmt::format("{}: cannot open", path));
  std::stringstream text;
  text << in.rdbuf();
  auto gsi = pm::parse_gsi(text.str());
  if (!gsi) return plumb::fail(plumb::Errc::parse_error, path + ": " + gsi.error().message);
  for (const auto& sk : gsi->skipped)
    spdlog::warn("{}: line {}: block not used: {}", path, sk.line, sk.reason);
  spdlog::info("{}: GSI, {} observations; times: {}", path, gsi->observations.size(),
               gsi->times_decoded    ? "block times decoded (docs/gsi.md §6)"
               : gsi->has_time_words ? "time words present but incomplete, none used"
                                     : "none in the file (plain polar blocks), none used");
  if (gsi->observations.empty())
    return plumb::fail(plumb::Errc::parse_error, fmt::format("{}: no observations", path));
  return pm::observations_of(*gsi);
}

}  // namespace

plumb::Result<std::vector<pm::Observation>> load_observations(const std::string& path,
                                                              std::optional<pm::AngleUnit> unit,
                                                              const std::string& format) {
  const bool gsi_ext = path.size() > 4 && (path.compare(path.size() - 4, 4, ".gsi") == 0 ||
                                           path.compare(path.size() - 4, 4, ".GSI") == 0);
  if (format == "gsi" || (format == "auto" && gsi_ext)) return load_observations_gsi(path);
  return load_observations_csv(path, unit);
}

// Layout: CSV `prism,n_m,e_m,u_m` in the platform frame (conventions §3).
plumb::Result<std::vector<pm::LayoutPoint>> load_layout(const std::string& path) {
  auto table = read_csv_file(path);
  if (!table) return plumb::unexpected(std::move(table).error());
  const CsvTable& t = *table;
  std::size_t cols[4] = {};
  const char* const names[4] = {"prism", "n_m", "e_m", "u_m"};
  for (int k = 0; k < 4; ++k) {
    auto c = require_column(t, {names[k]});
    if (!c) return plumb::unexpected(std::move(c).error());
    cols[k] = *c;
  }
  std::vector<pm::LayoutPoint> out;
  for (const CsvRow& row : t.rows) {
    auto prism = cell_text(t, row, cols[0]);
    if (!prism) return plumb::unexpected(std::move(prism).error());
    for (const auto& lp : out) {
      if (lp.prism == *prism) {
        return plumb::fail(plumb::Errc::parse_error,
                           fmt::format("{}: prism '{}' appears twice in the layout",
                                       cell_location(t, row, cols[0]), *prism));
      }
    }
    pm::LayoutPoint lp;
    lp.prism = *prism;
    for (int k = 0; k < 3; ++k) {
      auto v = cell_double(t, row, cols[k + 1]);
      if (!v) return plumb::unexpected(std::move(v).error());
      lp.p_m[static_cast<std::size_t>(k)] = *v;
    }
    out.push_back(std::move(lp));
  }
  return out;
}

int fail_input(const plumb::Error& e) {
  spdlog::error("{}", e.message);
  return kExitInput;
}

int fail_compute(const pm::GeometryError& e) {
  spdlog::error("{} ({})", e.message, pm::to_string(e.code));
  return kExitCompute;
}

json precision_json(const pm::InstrumentPrecision& p) {
  return {{"angle_arcsec", p.angle_arcsec}, {"dist_mm", p.dist_mm}, {"dist_ppm", p.dist_ppm}};
}

}  // namespace plumbctl::geodesy
