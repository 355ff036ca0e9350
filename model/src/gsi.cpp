// SPDX-License-Identifier: Apache-2.0
// Leica GSI-8 / GSI-16 parser: word slicing, per-word units, blocks to Observations
// (gsi.hpp; every rule and constant from docs/gsi.md).
#include "plumb/model/gsi.hpp"

#include <cmath>
#include <cstdint>

#include "gsi_words.hpp"
#include "plumb/units.hpp"

namespace plumb::model {
namespace {

using gsi_detail::FileState;
using gsi_detail::is_digit;
using gsi_detail::Kind;
using gsi_detail::kind_of;
using gsi_detail::LineParser;
using gsi_detail::Word;

constexpr char kEtx = '\x03';  // docs/gsi.md pitfalls: ETX

std::string strip_id(std::string_view data) {
  std::size_t i = 0;
  while (i + 1 < data.size() && data[i] == '0') ++i;  // an id of 0 stays "0"
  return std::string(data.substr(i));
}

// One block (a line) into an observation, a skip reason, or nothing (non-polar block).
Status parse_block(std::size_t line_no, std::string_view raw_line, GsiImport* out, FileState* st) {
  // Column offset of the body: leading blanks, then an optional '*'.
  std::size_t start = 0;
  while (start < raw_line.size() && raw_line[start] == ' ') ++start;
  std::size_t end = raw_line.size();
  while (end > start && (raw_line[end - 1] == ' ' || raw_line[end - 1] == '\t')) --end;
  if (start < end && raw_line[start] == '*') ++start;
  LineParser lp(line_no, raw_line.substr(start, end - start), start);
  bool gsi16 = false;
  auto words_r = lp.words(&gsi16);
  if (!words_r) {
    // A block that cannot be split into words: fatal only when it looks like a measurement.
    const std::string_view body = raw_line.substr(start, end - start);
    // Any "21." / "22." / "31." / "32." not preceded by a digit: a measurement word.
    bool measurement = false;
    for (std::size_t k = 0; k + 3 <= body.size(); ++k) {
      const std::string_view t = body.substr(k, 3);
      if ((k == 0 || !is_digit(body[k - 1])) &&
          (t == "21." || t == "22." || t == "31." || t == "32."))
        measurement = true;
    }
    if (measurement) return unexpected(words_r.error());
    out->warnings.push_back({line_no, "block skipped: " + words_r.error().message});
    ++out->blocks;
    ++out->other_blocks;
    return {};
  }
  std::vector<Word> words = std::move(*words_r);
  ++out->blocks;

  bool polar = false;
  for (const Word& w : words)
    if (w.wi == 21 || w.wi == 22) polar = true;

  // Words without a unit (short information field): errors where a unit is needed.
  std::vector<Word> kept;
  for (const Word& w : words) {
    if (w.short_info && w.wi != 11 && kind_of(w.wi) != Kind::other && kind_of(w.wi) != Kind::time) {
      const std::string msg = lp.where(w.number, w.wi) + "word shorter than its fixed width " +
                              "(information positions missing, no unit)";
      if (polar) return fail(Errc::parse_error, msg);
      out->warnings.push_back({line_no, msg + "; word ignored"});
      continue;
    }
    kept.push_back(w);
  }

  gsi_detail::SeenWords seen;
  for (const Word& w : kept) {
    if (kind_of(w.wi) == Kind::other) continue;
    if (!seen.emplace(w.wi, &w).second) {
      const std::string msg = lp.where(w.number, w.wi) + "WI repeated in one block";
      if (polar) return fail(Errc::parse_error, msg);
      out->warnings.push_back({line_no, msg + "; the first is used"});
    }
    if (kind_of(w.wi) == Kind::time) out->has_time_words = true;
  }

  const std::optional<std::int64_t> block_utc_ns =
      gsi_detail::block_time_utc_ns(seen, lp, line_no, out, st);

  GsiObservation g;
  g.line = line_no;
  g.gsi16 = gsi16;
  std::optional<double> hz, v, sd, hd;
  std::string missing;
  // A word this block does not need is decoded leniently: an error becomes a warning.
  auto optional_word = [&](const Error& e) {
    out->warnings.push_back({line_no, e.message + "; word ignored"});
  };
  for (const auto& [wi, wp] : seen) {
    const Word& w = *wp;
    switch (kind_of(wi)) {
      case Kind::point_id: {
        g.observation.prism = strip_id(w.data);
        if (w.info != "....") {
          bool numeric = w.info.size() == 4;
          for (char c : w.info)
            if (!is_digit(c)) numeric = false;
          if (!numeric) {
            const std::string msg = lp.where(w.number, wi) + "block number '" +
                                    std::string(w.info) + "' is not numeric";
            if (polar) return fail(Errc::parse_error, msg);
            out->warnings.push_back({line_no, msg});
            break;
          }
          g.block_number = std::stoi(std::string(w.info));
        }
        break;
      }
      case Kind::angle: {
        auto a = lp.angle(w);
        if (!a) return unexpected(a.error());
        if (a->placeholder) {
          missing += (missing.empty() ? "" : ", ") + std::string(wi == 21 ? "Hz" : "V") + " (WI " +
                     std::to_string(wi) + ") is a placeholder";
          break;
        }
        if (a->v < 0 || a->v > 360.0)
          return fail(Errc::parse_error, lp.where(w.number, wi) + "angle outside [0, 360] deg");
        (wi == 21 ? hz : v) = a->v;
        break;
      }
      case Kind::length: {
        auto l = lp.length(w);
        if (!l) {
          if (polar) return unexpected(l.error());
          optional_word(l.error());
          break;
        }
        if (l->placeholder) break;  // optional words: a placeholder is simply absent
        if (wi == 31) sd = l->v;
        if (wi == 32) hd = l->v;
        if (wi == 87) g.reflector_height_m = l->v;
        if (wi == 88) g.instrument_height_m = l->v;
        if (wi == 58) g.prism_constant_mm = units::m_to_mm(l->v);
        break;
      }
      case Kind::ppm_mm: {
        // Two signed values: ppm then mm, split at the inner sign (docs/gsi.md "WI 51").
        const std::string_view d = w.data;
        const std::size_t inner = d.find_first_of("+-");
        auto all_digits = [](std::string_view s) {
          if (s.empty()) return false;
          for (char c : s)
            if (!is_digit(c)) return false;
          return true;
        };
        if (inner == std::string_view::npos || !all_digits(d.substr(0, inner)) ||
            !all_digits(d.substr(inner + 1))) {
          const std::string msg = lp.where(w.number, wi) + "expected ppm and mm as " +
                                  "'+PPPP+MMM', got '" + std::string(w.data) + "'";
          if (!polar) {
            out->warnings.push_back({line_no, msg + "; word ignored"});
            break;
          }
          return fail(Errc::parse_error, msg);
        }
        const double ppm = std::stod(std::string(d.substr(0, inner)));
        const double mm = std::stod(std::string(d.substr(inner + 1)));
        g.ppm = w.sign == '-' ? -ppm : ppm;
        g.addition_constant_mm = d[inner] == '-' ? -mm : mm;
        break;
      }
      case Kind::time:
      case Kind::other:
        break;
    }
  }
  if (lp.dms_carried && !st->dms_warned) {
    out->warnings.push_back({line_no,
                             "DMS seconds rounded up to 60.0 (e.g. 090°18'60.0\"); "
                             "carried into the minutes (warned once per file)"});
    st->dms_warned = true;
  }
  if (!polar) {  // station, code, remark or other non-polar block
    ++out->other_blocks;
    bool station = false;  // docs/gsi.md §5: WI 16 or 84-86, 88 without angles
    for (const Word& w : words)
      if (w.wi == 16 || w.wi == 84 || w.wi == 85 || w.wi == 86 || w.wi == 88) station = true;
    if (station) {
      if (st->setup_has_observations) {
        ++st->setup;
        st->setup_has_observations = false;
      }
      st->any_station = true;
    }
    return {};
  }
  if (!hz && missing.find("Hz") == std::string::npos)
    missing += (missing.empty() ? "" : ", ") + std::string("no Hz (WI 21)");
  if (!v && missing.find("V (") == std::string::npos)
    missing += (missing.empty() ? "" : ", ") + std::string("no V (WI 22)");
  if (g.observation.prism.empty())
    missing += (missing.empty() ? "" : ", ") + std::string("no point id (WI 11)");
  if (!sd && v && hd) {
    const double sin_z = std::sin(units::deg_to_rad(*v));
    if (std::fabs(sin_z) > 1e-3) {  // s = HD / sin z, not for near-vertical sights
      sd = *hd / std::fabs(sin_z);
      g.distance_from_horizontal = true;
    }
  }
  if (!sd)
    missing += (missing.empty() ? "" : ", ") + std::string("no slope distance (WI 31)");
  else if (!(*sd > 0))
    missing +=
        (missing.empty() ? "" : ", ") + std::string("distance <= 0 (an angle-only pointing)");
  if (!missing.empty()) {
    out->skipped.push_back({line_no, missing});
    return {};
  }
  g.observation.hz_deg = units::wrap_360_deg(*hz);  // 400 gon == 0
  g.observation.v_deg = *v;
  if (!(*v < 360.0))
    return fail(Errc::parse_error, "line " + std::to_string(line_no) + ": V of 360 deg");
  g.observation.s_m = *sd;
  g.observation.utc_ns = block_utc_ns;
  g.face_two = *v > 180.0;  // docs/gsi.md "Faces": face II has V > 180 deg (200 gon)
  g.setup = st->setup;
  st->setup_has_observations = true;
  out->observations.push_back(std::move(g));
  return {};
}

}  // namespace

Result<GsiImport> parse_gsi(std::string_view text) {
  GsiImport out;
  FileState st;
  std::size_t line_no = 1;
  std::size_t i = 0;
  std::string line;
  while (i <= text.size()) {
    // Lines end in CR, LF or CRLF (docs/gsi.md pitfalls); ETX characters are dropped.
    line.clear();
    while (i < text.size() && text[i] != '\r' && text[i] != '\n') {
      if (text[i] != kEtx && text[i] != '\x1a') line.push_back(text[i]);  // ETX, Ctrl-Z (EOF)
      ++i;
    }
    std::string_view l = line;
    std::size_t first = 0;
    while (first < l.size() && (l[first] == ' ' || l[first] == '\t')) ++first;
    const bool blank = first == l.size();
    if (!blank && l[first] != '!') {
      auto r = parse_block(line_no, l, &out, &st);
      if (!r) return unexpected(r.error());
    }
    if (i >= text.size()) break;
    if (text[i] == '\r' && i + 1 < text.size() && text[i + 1] == '\n') ++i;
    ++i;
    ++line_no;
  }
  out.setups = out.observations.empty() ? (st.any_station ? 1 : 0) : st.setup + 1;
  out.times_decoded = !out.observations.empty();
  for (const auto& g : out.observations)
    if (!g.observation.utc_ns) out.times_decoded = false;
  return out;
}

std::vector<Observation> observations_of(const GsiImport& gsi) {
  std::vector<Observation> out;
  out.reserve(gsi.observations.size());
  for (const auto& g : gsi.observations) out.push_back(g.observation);
  return out;
}

Status assign_pointing_times(GsiImport& gsi, std::span<const std::int64_t> utc_ns) {
  if (utc_ns.size() != gsi.observations.size())
    return fail(Errc::invalid_argument,
                "pointing times: " + std::to_string(utc_ns.size()) + " times for " +
                    std::to_string(gsi.observations.size()) + " GSI observations");
  for (std::size_t k = 0; k < utc_ns.size(); ++k)
    gsi.observations[k].observation.utc_ns = utc_ns[k];
  gsi.times_from_external_source = true;
  return {};
}

}  // namespace plumb::model
