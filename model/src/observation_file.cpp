// SPDX-License-Identifier: Apache-2.0
// Observation files: GSI (gsi.hpp) or the observation CSV (docs/calibration.md
// "Observation CSV") to FileObservation lists (field_session.hpp).
#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <string>

#include "plumb/csv_records.hpp"
#include "plumb/enum_names.hpp"
#include "plumb/model/field_session.hpp"
#include "plumb/model/geometry.hpp"
#include "plumb/model/gsi.hpp"
#include "plumb/time_text.hpp"
#include "plumb/units.hpp"

namespace plumb::model {
namespace {

struct Row {
  std::size_t line = 0;
  std::vector<std::string> cells;
};

bool parse_double(const std::string& s, double* v) {
  const char* first = s.data();
  const char* last = s.data() + s.size();
  if (first != last && *first == '+') ++first;
  const auto [p, ec] = std::from_chars(first, last, *v);
  return ec == std::errc{} && p == last && std::isfinite(*v);
}

// A time_utc cell (plumb/time_text.hpp: RFC 3339, UTC when without zone) to ns, within
// 1970..2199: grouping subtracts times, which must not overflow.
std::optional<std::int64_t> parse_iso_utc_ns(std::string_view s) {
  constexpr std::int64_t kYear2200Ns = 7'258'118'400LL * 1'000'000'000LL;
  const auto t = plumb::parse_timestamp(s);
  if (!t || *t < 0 || *t >= kYear2200Ns) return std::nullopt;
  return *t;
}

bool ends_with_gsi(std::string_view name) {
  if (name.size() < 4) return false;
  const std::string ext = ascii_lower(name.substr(name.size() - 4));
  return ext == ".gsi";
}

// First data line looks like a GSI word: optional '*', two digits, and a sign at position 7.
bool looks_like_gsi(std::string_view bytes) {
  std::size_t i = 0;
  if (bytes.size() >= 3 && bytes.substr(0, 3) == "\xEF\xBB\xBF") return false;  // BOM: CSV
  while (i < bytes.size()) {
    std::size_t eol = bytes.find_first_of("\r\n", i);
    if (eol == std::string_view::npos) eol = bytes.size();
    std::string_view l = trim_blanks(bytes.substr(i, eol - i));
    i = eol + 1;
    if (l.empty() || l.front() == '!' || l.front() == '#' || l.front() == '\x03') continue;
    if (l.front() == '*') l.remove_prefix(1);
    return l.size() >= 7 && std::isdigit(static_cast<unsigned char>(l[0])) &&
           std::isdigit(static_cast<unsigned char>(l[1])) &&
           l.substr(0, 7).find_first_of("+-") != std::string_view::npos &&
           l.find(',') == std::string_view::npos;
  }
  return false;
}

Result<ObservationFile> from_gsi(std::string_view bytes, std::string_view name) {
  auto g = parse_gsi(bytes);
  if (!g) return fail(Errc::parse_error, std::string(name) + ": " + g.error().message);
  ObservationFile f;
  f.format = ObservationFormat::gsi;
  f.setups = g->setups;
  for (const auto& w : g->warnings) f.warnings.push_back({w.line, w.message});
  for (const auto& s : g->skipped) f.warnings.push_back({s.line, "block not used: " + s.reason});
  std::sort(f.warnings.begin(), f.warnings.end(),
            [](const FileWarning& a, const FileWarning& b) { return a.line < b.line; });
  for (const auto& o : g->observations) {
    FileObservation fo;
    fo.line = o.line;
    fo.point = o.observation.prism;
    fo.hz_deg = o.observation.hz_deg;
    fo.v_deg = o.observation.v_deg;
    fo.s_m = o.observation.s_m;
    fo.face = o.face_two ? 2 : 1;
    fo.utc_ns = o.observation.utc_ns;
    fo.setup = o.setup;
    f.observations.push_back(std::move(fo));
  }
  f.times_in_file = g->times_decoded;
  if (g->has_time_words && !g->times_decoded && !f.observations.empty())
    f.warnings.push_back({0,
                          "the file has time words but not every observation has a "
                          "complete time (time and date): block times not used"});
  return f;
}

}  // namespace

constexpr EnumName<ObservationFormat> kObservationFormatNames[] = {
    {ObservationFormat::auto_detect, "auto"},
    {ObservationFormat::gsi, "gsi"},
    {ObservationFormat::csv, "csv"},
};

const char* to_string(ObservationFormat f) noexcept {
  return name_of(kObservationFormatNames, f, "auto");
}

std::optional<ObservationFormat> observation_format_from_string(std::string_view s) noexcept {
  return from_name(kObservationFormatNames, s);
}

Result<ObservationFile> parse_observation_csv(std::string_view text, std::string_view name_v) {
  const std::string name(name_v);
  std::vector<std::string> header;
  std::size_t header_line = 0;
  std::vector<Row> rows;
  CsvRecords records(text);
  CsvRecord record;
  while (records.next(record)) {
    Row row{record.line, std::move(record.cells)};
    const std::size_t line_no = row.line;
    if (header.empty()) {
      for (const auto& c : row.cells) {
        if (c.empty())
          return fail(Errc::parse_error,
                      name + ":" + std::to_string(line_no) + ": empty column name in the header");
        header.push_back(ascii_lower(c));
      }
      header_line = line_no;
      continue;
    }
    rows.push_back(std::move(row));
  }
  if (const auto& err = records.error())
    return fail(Errc::parse_error, name + ":" + std::to_string(err->line) + ": " + err->message);
  if (header.empty()) return fail(Errc::parse_error, name + ": no header line (the file is empty)");
  auto col = [&](std::string_view n) -> std::optional<std::size_t> {
    for (std::size_t k = 0; k < header.size(); ++k)
      if (header[k] == n) return k;
    return std::nullopt;
  };
  const std::string where_header = name + ":" + std::to_string(header_line) + ": ";
  auto point_col = col("prism");
  if (!point_col) point_col = col("point");
  if (!point_col)
    return fail(Errc::parse_error, where_header + "the header has no column 'prism' or 'point'");
  struct AngleCol {
    std::size_t index;
    AngleUnit unit;
  };
  auto angle_col = [&](const std::string& base) -> std::optional<AngleCol> {
    if (auto k = col(base + "_deg")) return AngleCol{*k, AngleUnit::deg};
    if (auto k = col(base + "_gon")) return AngleCol{*k, AngleUnit::gon};
    if (auto k = col(base + "_dms")) return AngleCol{*k, AngleUnit::dms};
    if (auto k = col(base)) return AngleCol{*k, AngleUnit::deg};
    return std::nullopt;
  };
  const auto hz_col = angle_col("hz");
  const auto v_col = angle_col("v");
  if (!hz_col || !v_col)
    return fail(Errc::parse_error, where_header + "the header has no column '" +
                                       std::string(hz_col ? "v" : "hz") + "_deg', '_gon', " +
                                       "'_dms' or plain");
  auto s_col = col("s_m");
  if (!s_col) s_col = col("s");
  if (!s_col)
    return fail(Errc::parse_error, where_header + "the header has no column 's_m' or 's'");
  const auto utc_col = col("utc_ns");
  const auto time_col = col("time_utc");
  const auto setup_col = col("setup");

  ObservationFile f;
  f.format = ObservationFormat::csv;
  std::size_t max_setup = 0;
  bool all_times = true;
  for (const Row& row : rows) {
    const std::string at = name + ":" + std::to_string(row.line) + ": ";
    auto cell = [&](std::size_t k) -> std::string {
      return k < row.cells.size() ? row.cells[k] : std::string();
    };
    auto number = [&](std::size_t k, double* v) -> Status {
      const std::string c = cell(k);
      if (c.empty())
        return fail(Errc::parse_error, at + "column '" + header[k] + "': missing value");
      if (!parse_double(c, v))
        return fail(Errc::parse_error,
                    at + "column '" + header[k] + "': expected a number, got '" + c + "'");
      return {};
    };
    FileObservation o;
    o.line = row.line;
    o.point = cell(*point_col);
    if (o.point.empty())
      return fail(Errc::parse_error, at + "column '" + header[*point_col] + "': missing value");
    double angles[2] = {};
    const AngleCol cols[2] = {*hz_col, *v_col};
    for (int k = 0; k < 2; ++k) {
      double raw = 0;
      if (auto st = number(cols[k].index, &raw); !st) return unexpected(st.error());
      if (cols[k].unit == AngleUnit::dms) {
        // DDD.MMSS: minutes and seconds below 60 (seconds of exactly 60 are carried, as GSI).
        const double a = std::fabs(raw);
        const double deg = std::floor(a + 1e-12);
        const double rest = (a - deg) * 100.0;
        const double min = std::floor(rest + 1e-9);
        const double sec = (rest - min) * 100.0;
        if (min >= 60.0 || sec > 60.0 + 1e-6)
          return fail(Errc::parse_error, at + "column '" + header[cols[k].index] +
                                             "': " + cell(cols[k].index) +
                                             " is not DDD.MMSS (minutes and seconds < 60)");
      }
      angles[k] = angle_to_deg(raw, cols[k].unit);
      if (!(angles[k] >= 0.0 && angles[k] < 360.0))
        return fail(Errc::parse_error, at + "column '" + header[cols[k].index] +
                                           "': " + cell(cols[k].index) +
                                           " is outside [0, 360) deg (400 gon)");
    }
    o.hz_deg = angles[0];
    o.v_deg = angles[1];
    if (!(o.v_deg > 0.0))
      return fail(Errc::parse_error, at + "zenith angle of 0: not a polar observation");
    if (auto st = number(*s_col, &o.s_m); !st) return unexpected(st.error());
    if (!(o.s_m > 0.0)) {
      f.warnings.push_back({row.line, "observation of " + o.point + " not used: slope distance " +
                                          cell(*s_col) + " m (an angle-only pointing)"});
      continue;
    }
    o.face = o.v_deg > 180.0 ? 2 : 1;
    if (utc_col && !cell(*utc_col).empty()) {
      const std::string c = cell(*utc_col);
      std::int64_t ns = 0;
      const auto [p, ec] = std::from_chars(c.data(), c.data() + c.size(), ns);
      // 1970-01-01 .. 2200-01-01: grouping subtracts times, which must not overflow.
      if (ec != std::errc{} || p != c.data() + c.size() || ns < 0 ||
          ns >= 7'258'118'400'000'000'000LL)
        return fail(Errc::parse_error, at + "column 'utc_ns': expected ns since 1970 (up to " +
                                           "year 2199), got '" + c + "'");
      o.utc_ns = ns;
    } else if (time_col && !cell(*time_col).empty()) {
      const auto ns = parse_iso_utc_ns(cell(*time_col));
      if (!ns)
        return fail(Errc::parse_error,
                    at + "column 'time_utc': expected YYYY-MM-DDTHH:MM:SS[.f]Z (1970-2199), " +
                        "got '" + cell(*time_col) + "'");
      o.utc_ns = *ns;
    }
    if (!o.utc_ns) all_times = false;
    if (setup_col && !cell(*setup_col).empty()) {
      double sv = 0;
      if (auto st = number(*setup_col, &sv); !st) return unexpected(st.error());
      if (sv < 0 || sv > 1e6 || sv != std::floor(sv))
        return fail(Errc::parse_error, at + "column 'setup': expected 0, 1, 2, ...");
      o.setup = static_cast<std::size_t>(sv);
      max_setup = std::max(max_setup, o.setup);
    }
    f.observations.push_back(std::move(o));
  }
  f.setups = f.observations.empty() ? 0 : max_setup + 1;
  f.times_in_file = all_times && !f.observations.empty();
  return f;
}

Result<ObservationFile> parse_observation_file(std::string_view bytes, std::string_view name,
                                               ObservationFormat format) {
  if (format == ObservationFormat::auto_detect)
    format = ends_with_gsi(name) || looks_like_gsi(bytes) ? ObservationFormat::gsi
                                                          : ObservationFormat::csv;
  if (format == ObservationFormat::gsi) return from_gsi(bytes, name);
  return parse_observation_csv(bytes, name);
}

std::vector<Observation> to_observations(std::span<const FileObservation> obs) {
  std::vector<Observation> out;
  out.reserve(obs.size());
  for (const auto& o : obs) out.push_back({o.point, o.hz_deg, o.v_deg, o.s_m, o.utc_ns});
  return out;
}

}  // namespace plumb::model
