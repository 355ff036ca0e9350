// SPDX-License-Identifier: Apache-2.0
// GSI-8/GSI-16 import: docs/gsi.md's worked examples, every unit code, faces, line endings,
// placeholders, and malformed words reported with line and word.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string>

#include "plumb/model/gsi.hpp"

namespace plumb::model {
namespace {

constexpr double kRad = std::numbers::pi / 180.0;

std::string read_fixture(const std::string& name) {
  std::ifstream in(std::string(PLUMB_SOURCE_DIR) + "/tests/data/gsi/" + name, std::ios::binary);
  EXPECT_TRUE(in.good()) << name;
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

GsiImport parse_ok(const std::string& text) {
  auto r = parse_gsi(text);
  EXPECT_TRUE(r.has_value()) << (r ? "" : r.error().message);
  return r ? *r : GsiImport{};
}

std::string parse_error(const std::string& text) {
  auto r = parse_gsi(text);
  EXPECT_FALSE(r.has_value()) << text;
  if (r) return {};
  EXPECT_EQ(r.error().code, Errc::parse_error);
  return r.error().message;
}

// docs/gsi.md "Worked examples", GSI-8 (TPS400 manual, '21..022' read as '21.022').
TEST(GsiImport, WorkedExampleGsi8) {
  const GsiImport g = parse_ok(read_fixture("tps400_example.gsi"));
  ASSERT_EQ(g.observations.size(), 1u);
  const GsiObservation& o = g.observations[0];
  EXPECT_FALSE(o.gsi16);
  EXPECT_EQ(o.observation.prism, "D19");
  EXPECT_FALSE(o.block_number.has_value());
  EXPECT_NEAR(o.observation.hz_deg, 166.41826 * 0.9, 1e-12);  // gon -> deg
  EXPECT_NEAR(o.observation.v_deg, 96.35023 * 0.9, 1e-12);
  EXPECT_NEAR(o.observation.s_m, 6.649, 1e-12);
  ASSERT_TRUE(o.prism_constant_mm.has_value());
  EXPECT_NEAR(*o.prism_constant_mm, 34.4, 1e-9);
  ASSERT_TRUE(o.reflector_height_m.has_value());
  EXPECT_NEAR(*o.reflector_height_m, 1.700, 1e-12);
  EXPECT_FALSE(o.instrument_height_m.has_value());
  EXPECT_FALSE(o.face_two);
  // docs/gsi.md check: HD = SD sin V = 6.638; dE = HD sin Hz = 3.341; dN = HD cos Hz = -5.736.
  const double hd = o.observation.s_m * std::sin(o.observation.v_deg * kRad);
  EXPECT_NEAR(hd, 6.638, 5e-4);
  EXPECT_NEAR(hd * std::sin(o.observation.hz_deg * kRad), 3.341, 5e-4);
  EXPECT_NEAR(hd * std::cos(o.observation.hz_deg * kRad), -5.736, 5e-4);
}

// docs/gsi.md "Worked examples", GSI-16.
TEST(GsiImport, WorkedExampleGsi16) {
  const GsiImport g = parse_ok(read_fixture("gsi16_example.gsi"));
  ASSERT_EQ(g.observations.size(), 1u);
  const GsiObservation& o = g.observations[0];
  EXPECT_TRUE(o.gsi16);
  EXPECT_EQ(o.observation.prism, "GDEM5415");
  ASSERT_TRUE(o.block_number.has_value());
  EXPECT_EQ(*o.block_number, 2);
  EXPECT_NEAR(o.observation.hz_deg, 35.0 + 45.0 / 60 + 10.0 / 3600, 1e-12);
  EXPECT_NEAR(o.observation.v_deg, 91.0 + 17.0 / 60 + 51.0 / 3600, 1e-12);
  EXPECT_NEAR(o.observation.s_m, 13.825, 1e-12);
  EXPECT_EQ(*o.ppm, 17.0);
  EXPECT_EQ(*o.addition_constant_mm, 0.0);
  EXPECT_NEAR(*o.reflector_height_m, 1.300, 1e-12);
  EXPECT_NEAR(*o.instrument_height_m, 1.324, 1e-12);
  // docs/gsi.md: E 8.0757244, N 11.2167420, Z = SD cos V + hi - hr = -0.2890493.
  const double s = o.observation.s_m, v = o.observation.v_deg * kRad;
  const double hz = o.observation.hz_deg * kRad;
  EXPECT_NEAR(s * std::sin(v) * std::sin(hz), 8.0757244, 1e-7);
  EXPECT_NEAR(s * std::sin(v) * std::cos(hz), 11.2167420, 1e-7);
  EXPECT_NEAR(s * std::cos(v) + *o.instrument_height_m - *o.reflector_height_m, -0.2890493, 1e-7);
}

// One observation block per unit code (docs/gsi.md "Unit codes"); expected values by hand.
TEST(GsiImport, EveryUnitCode) {
  struct Case {
    const char* hz_word;
    double hz_deg;
    const char* s_word;
    double s_m;
  };
  const Case cases[] = {
      // code 2: 100.00000 gon = 90 deg;         code 0: 12.345 m
      {"21.002+10000000 ", 90.0, "31..00+00012345 ", 12.345},
      // code 3: 123.45678 deg;                  code 1: 12.345 ft * 0.3048 = 3.762756 m
      {"21.003+12345678 ", 123.45678, "31..01+00012345 ", 3.762756},
      // code 4: 123 30' 45.0" = 123.5125 deg;   code 6: 12.3456 m
      {"21.004+12330450 ", 123.5125, "31..06+00123456 ", 12.3456},
      // code 5: 1600.0000 mil * 360/6400 = 90 deg; code 7: 12.3456 ft = 3.76293888 m
      {"21.005+16000000 ", 90.0, "31..07+00123456 ", 3.76293888},
      // code 4 with tenths: 0 00' 00.1" = 2.7778e-5 deg; code 8: 12.34567 m
      {"21.004+00000001 ", 0.1 / 3600.0, "31..08+01234567 ", 12.34567},
  };
  for (const Case& c : cases) {
    const std::string line =
        std::string("11....+000000P1 ") + c.hz_word + "22.003+09000000 " + c.s_word + "\n";
    SCOPED_TRACE(line);
    const GsiImport g = parse_ok(line);
    ASSERT_EQ(g.observations.size(), 1u);
    EXPECT_NEAR(g.observations[0].observation.hz_deg, c.hz_deg, 1e-12);
    EXPECT_NEAR(g.observations[0].observation.v_deg, 90.0, 1e-12);
    EXPECT_NEAR(g.observations[0].observation.s_m, c.s_m, 1e-12);
  }
}

// The hand-made TV1 fixture: GSI-16, units changing per word and block, both faces,
// a '!' comment, a blank line, a block without its final blank, ETX at the end.
TEST(GsiImport, MixedUnitsAndBothFaces) {
  const GsiImport g = parse_ok(read_fixture("two_faces_mixed_units.gsi"));
  ASSERT_EQ(g.observations.size(), 4u);
  EXPECT_EQ(g.blocks, 4u);
  const auto& o = g.observations;
  // P1: Hz 9.84113 deg (code 3); V 102.23926 gon (code 2) = 92.015334 deg; 9.953 m (code 0).
  EXPECT_EQ(o[0].observation.prism, "P1");
  EXPECT_EQ(*o[0].block_number, 1);
  EXPECT_NEAR(o[0].observation.hz_deg, 9.84113, 1e-12);
  EXPECT_NEAR(o[0].observation.v_deg, 92.015334, 1e-12);
  EXPECT_NEAR(o[0].observation.s_m, 9.953, 1e-12);
  EXPECT_NEAR(*o[0].reflector_height_m, 0.0, 1e-15);
  EXPECT_EQ(o[0].line, 2u);
  // P2: Hz 10 13' 50.6" (code 4); V 91 57' 15.6"; 10.1402 m (code 6).
  EXPECT_NEAR(o[1].observation.hz_deg, 10.0 + 13.0 / 60 + 50.6 / 3600, 1e-12);
  EXPECT_NEAR(o[1].observation.v_deg, 91.0 + 57.0 / 60 + 15.6 / 3600, 1e-12);
  EXPECT_NEAR(o[1].observation.s_m, 10.1402, 1e-12);
  // P3 (line 5, after the blank line; no final blank): Hz 194.3103 mil = 10.92995438 deg;
  // V 92.01892 deg (code 3); 9.88532 m (code 8).
  EXPECT_EQ(o[2].line, 5u);
  EXPECT_NEAR(o[2].observation.hz_deg, 194.3103 * 360.0 / 6400.0, 1e-12);
  EXPECT_NEAR(o[2].observation.v_deg, 92.01892, 1e-12);
  EXPECT_NEAR(o[2].observation.s_m, 9.88532, 1e-12);
  // P1 face II: Hz 189.84113 deg; V 267 59' 04.8" (> 180: face II, kept as measured).
  EXPECT_FALSE(o[0].face_two);
  EXPECT_TRUE(o[3].face_two);
  EXPECT_NEAR(o[3].observation.hz_deg, 189.84113, 1e-12);
  EXPECT_NEAR(o[3].observation.v_deg, 267.0 + 59.0 / 60 + 4.8 / 3600, 1e-12);
  // Index error (docs/gsi.md "Faces"): (360 - V1 - V2)/2 = (360 - 92.015334 - 267.98466667)/2
  // = -3.3333e-7 deg: the two faces decode consistently.
  EXPECT_NEAR((360.0 - o[0].observation.v_deg - o[3].observation.v_deg) / 2, -3.3333e-7, 1e-10);
  EXPECT_FALSE(g.has_time_words);
  EXPECT_FALSE(o[0].observation.utc_ns.has_value());
}

TEST(GsiImport, LineEndingsAndBlanks) {
  const std::string b1 = "11....+00000001 21.003+01000000 22.003+09000000 31..00+00010000 ";
  const std::string b2 = "11....+00000002 21.003+02000000 22.003+09100000 31..00+00020000 ";
  for (const std::string& eol : {std::string("\n"), std::string("\r"), std::string("\r\n")}) {
    SCOPED_TRACE(static_cast<int>(eol.size()) + eol[0]);
    const std::string text = "! comment" + eol + b1 + eol + eol + "   " + eol + b2 + eol;
    const GsiImport g = parse_ok(text);
    ASSERT_EQ(g.observations.size(), 2u);
    EXPECT_EQ(g.observations[0].line, 2u);
    EXPECT_EQ(g.observations[1].line, 5u);
    EXPECT_EQ(g.observations[1].observation.prism, "2");
  }
  // Mixed endings, no final line end, ETX and Ctrl-Z at the end.
  const GsiImport g = parse_ok(b1 + "\r\n" + b2 + "\x03\x1a");
  EXPECT_EQ(g.observations.size(), 2u);
}

TEST(GsiImport, MissingFinalBlankAndZeroId) {
  // The final blank is missing; an id of 0 stays "0" (docs/gsi.md pitfalls).
  const GsiImport g = parse_ok("11....+00000000 21.003+01000000 22.003+09000000 31..00+00010000");
  ASSERT_EQ(g.observations.size(), 1u);
  EXPECT_EQ(g.observations[0].observation.prism, "0");
  EXPECT_NEAR(g.observations[0].observation.s_m, 10.0, 1e-12);
  const GsiImport g16 = parse_ok(
      "*110001+0000000000000000 21.003+0000000001000000 22.003+0000000009000000 "
      "31..00+0000000000010000");
  ASSERT_EQ(g16.observations.size(), 1u);
  EXPECT_EQ(g16.observations[0].observation.prism, "0");
  EXPECT_TRUE(g16.observations[0].gsi16);
}

TEST(GsiImport, GsiSixteenWithoutStar) {
  // "usually starts with *, but not always: detect by word length too".
  const GsiImport g = parse_ok(
      "110001+00000000000000P7 21.003+0000000001000000 22.003+0000000009000000 "
      "31..00+0000000000010000 \n");
  ASSERT_EQ(g.observations.size(), 1u);
  EXPECT_TRUE(g.observations[0].gsi16);
  EXPECT_EQ(g.observations[0].observation.prism, "P7");
}

TEST(GsiImport, PlaceholderWords) {
  // Placeholder in an optional word (87): absent. In the distance: block skipped with reason.
  const std::string text =
      "11....+00000001 21.003+01000000 22.003+09000000 31..00+00010000 87..10+-------- \n"
      "11....+00000002 21.003+02000000 22.003+09000000 31..00+-------- \n"
      "11....+00000003 21.003+-------- 22.003+09000000 31..00+00010000 \n"
      "11....+00000004 21.003+03000000 22.003+09000000 32..00+00010000 \n";
  const GsiImport g = parse_ok(text);
  ASSERT_EQ(g.observations.size(), 2u);
  EXPECT_FALSE(g.observations[0].reflector_height_m.has_value());
  ASSERT_EQ(g.skipped.size(), 2u);
  EXPECT_EQ(g.skipped[0].line, 2u);
  EXPECT_NE(g.skipped[0].reason.find("slope distance"), std::string::npos);
  EXPECT_EQ(g.skipped[1].line, 3u);
  EXPECT_NE(g.skipped[1].reason.find("placeholder"), std::string::npos);
  // Line 4: only a horizontal distance (old files: 32); s = HD / sin V = 10 m at V = 90.
  EXPECT_TRUE(g.observations[1].distance_from_horizontal);
  EXPECT_NEAR(g.observations[1].observation.s_m, 10.0, 1e-12);
}

TEST(GsiImport, StationBlocksAndTimeWordsAreCounted) {
  const GsiImport g = parse_ok(
      "11....+0000STN1 84..10+00001000 85..10+00002000 86..10+00000100 88..10+00001500 \n"
      "11....+00000001 19..40+12131415 21.003+01000000 22.003+09000000 31..00+00010000 \n");
  EXPECT_EQ(g.blocks, 2u);
  EXPECT_EQ(g.other_blocks, 1u);
  EXPECT_EQ(g.observations.size(), 1u);
  EXPECT_TRUE(g.has_time_words);
  GsiImport t = g;
  const std::int64_t times[] = {1'700'000'000'000'000'000};
  ASSERT_TRUE(assign_pointing_times(t, times).has_value());
  EXPECT_TRUE(t.times_from_external_source);
  EXPECT_EQ(*observations_of(t)[0].utc_ns, times[0]);
  const std::int64_t two[] = {1, 2};
  EXPECT_FALSE(assign_pointing_times(t, two).has_value());
}

TEST(GsiImport, MalformedWordsGiveLineAndWord) {
  const std::string ok1 = "11....+00000001 21.003+01000000 22.003+09000000 31..00+00010000 \n";
  struct Case {
    std::string text;
    const char* where;
    const char* what;
  };
  const Case cases[] = {
      {ok1 + "11....+00000002 21.003+0100A000 22.003+09000000 \n", "line 2, word 2 (WI 21)",
       "non-numeric"},
      {ok1 + "11....+00000002 21.003*01000000 \n", "line 2, word 2, column 23", "'+' or '-'"},
      {ok1 + "11....+00000002 2X.003+01000000 22.003+09000000 \n", "line 2, word 2, column 17",
       "word index"},
      {"11....+00000002 21.000+01000000 22.003+09000000 31..00+00010000 \n",
       "line 1, word 2 (WI 21)", "not an angle unit"},
      {"11....+00000002 21.003+01000000 22.003+09000000 31..03+00010000 \n",
       "line 1, word 4 (WI 31)", "not a length unit"},
      {"11....+00000002 21.004+01061000 22.003+09000000 31..00+00010000 \n",
       "line 1, word 2 (WI 21)", "minutes or seconds"},
      {"11....+00000002 21.004+01059700 22.003+09000000 31..00+00010000 \n",
       "line 1, word 2 (WI 21)", "minutes or seconds"},
      {"11....+00000002 21.003+01000000 22.003+0900 \n", "line 1, word 3", "incomplete word"},
      {"\n\n11....+00000002 21.003+01000000 21.003+01000000 22.003+09000000 \n",
       "line 3, word 3 (WI 21)", "repeated"},
      {"*110002+00000000000000P1X21.003+0000000001000000 \n", "line 1, word 1", "blank"},
      {"11....+00000002 21.003+01000000 22.003+09000000 51....+0000x000 \n",
       "line 1, word 4 (WI 51)", "ppm"},
      {"11....+00000002 21.003-01000000 22.003+09000000 31..00+00010000 \n",
       "line 1, word 2 (WI 21)", "outside"},
      {"11....+00000002 21.002+10000000 22.002+40000000 31..00+00010000 \n", "line 1", "V of 360"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.text);
    const std::string msg = parse_error(c.text);
    EXPECT_NE(msg.find(c.where), std::string::npos) << msg;
    EXPECT_NE(msg.find(c.what), std::string::npos) << msg;
  }
}

// docs/gsi.md "Real-file pitfalls": a real-job-shaped file with code and remark blocks, a
// station block whose height word is short (two information characters missing, then two
// blanks), DMS seconds rounded to 60, an angle-only pointing and two setups with repeated ids.
TEST(GsiImport, RealJobPitfalls) {
  const GsiImport g = parse_ok(read_fixture("real_job_pitfalls.gsi"));
  ASSERT_EQ(g.observations.size(), 6u);
  EXPECT_EQ(g.setups, 2u);
  EXPECT_EQ(g.other_blocks, 5u);  // code, station, date, remark, station
  const char* ids[] = {"P1", "P2", "P3", "P1", "P2", "P3"};
  for (std::size_t k = 0; k < 6; ++k) {
    EXPECT_EQ(g.observations[k].observation.prism, ids[k]);
    EXPECT_EQ(g.observations[k].setup, k < 3 ? 0u : 1u);
    EXPECT_TRUE(g.observations[k].gsi16);
  }
  // 090°18'60.0" carried to 090°19'00.0", with one warning for the file.
  EXPECT_NEAR(g.observations[1].observation.v_deg, 90.0 + 19.0 / 60.0, 1e-12);
  EXPECT_NEAR(g.observations[0].observation.hz_deg, 10.0 + 5.0 / 60.0, 1e-12);
  std::size_t dms_warnings = 0, short_warnings = 0;
  for (const auto& w : g.warnings) {
    if (w.message.find("60.0") != std::string::npos) ++dms_warnings;
    if (w.message.find("shorter than its fixed width") != std::string::npos) {
      ++short_warnings;
      EXPECT_EQ(w.line, 3u);
      EXPECT_NE(w.message.find("WI 86"), std::string::npos) << w.message;
    }
  }
  EXPECT_EQ(dms_warnings, 1u);
  EXPECT_EQ(short_warnings, 1u);
  // The angle-only pointing (zero distance) is skipped with its reason.
  ASSERT_EQ(g.skipped.size(), 1u);
  EXPECT_EQ(g.skipped[0].line, 9u);
  EXPECT_NE(g.skipped[0].reason.find("angle-only"), std::string::npos);
  // Block times: date 18.12 from WI 561, year 2026 from WI 562, time per block (WI 560).
  EXPECT_TRUE(g.has_time_words);
  EXPECT_TRUE(g.times_decoded);
  const std::int64_t day_ns = 1'797'552'000LL * 1'000'000'000LL;  // 2026-12-18T00:00:00Z
  EXPECT_EQ(*g.observations[0].observation.utc_ns,
            day_ns + ((10 * 60 + 15) * 60) * 1'000'000'000LL);
  EXPECT_EQ(*g.observations[5].observation.utc_ns,
            day_ns + ((10 * 60 + 31) * 60) * 1'000'000'000LL);
}

TEST(GsiImport, BrokenFixedWidthInAnObservationBlockIsAnError) {
  // The same short word in a block with angles is needed data without a unit: an error.
  const std::string msg = parse_error(
      "*110003+00000000000000P1 21.324+0000000001005000 22.324+0000000009018300 "
      "31..+0000000001000000 \n");
  EXPECT_NE(msg.find("line 1, word 4 (WI 31)"), std::string::npos) << msg;
  EXPECT_NE(msg.find("shorter"), std::string::npos) << msg;
}

TEST(GsiImport, WordsSplitOnRunsOfBlanksAndMixedWidths) {
  // Two blanks between words and a GSI-8 word inside a GSI-16 block still decode.
  const GsiImport g = parse_ok(
      "*110001+00000000000000P1  21.003+0000000001000000   22.003+09000000 "
      "31..00+0000000000010000\n");
  ASSERT_EQ(g.observations.size(), 1u);
  EXPECT_NEAR(g.observations[0].observation.hz_deg, 10.0, 1e-12);
  EXPECT_NEAR(g.observations[0].observation.v_deg, 90.0, 1e-12);
  EXPECT_NEAR(g.observations[0].observation.s_m, 10.0, 1e-12);
}

TEST(GsiImport, MalformedStationCodeAndRemarkBlocksAreWarnings) {
  const GsiImport g = parse_ok(
      "*41....+0000000000000X1 \n"                           // code block: data of 15 characters
      "*84..10+00000000001.0000 85..10+0000000000002000 \n"  // '.' inside numeric data
      "*71....+REMARK WITH BLANKS \n"                        // remark text with blanks
      "*110001+00000000000000P1 21.003+0000000001000000 22.003+0000000009000000 "
      "31..08+0000000001000000 \n");
  ASSERT_EQ(g.observations.size(), 1u);
  EXPECT_EQ(g.other_blocks, 3u);
  ASSERT_GE(g.warnings.size(), 3u);
  EXPECT_EQ(g.warnings[0].line, 1u);
  EXPECT_EQ(g.warnings[1].line, 2u);
  EXPECT_NE(g.warnings[1].message.find("decimal point"), std::string::npos)
      << g.warnings[1].message;
  EXPECT_EQ(g.warnings[2].line, 3u);
}

TEST(GsiImport, DecimalPointInAnObservationIsNamed) {
  const std::string msg = parse_error(
      "*110001+00000000000000P1 21.003+0000000001000000 22.003+0000000009000000 "
      "31..08+00000000010.0000 \n");
  EXPECT_NE(msg.find("line 1, word 4 (WI 31)"), std::string::npos) << msg;
  EXPECT_NE(msg.find("decimal point inside numeric data '00000000010.0000'"), std::string::npos)
      << msg;
}

TEST(GsiImport, DmsSecondsOfSixtyCarryIntoDegrees) {
  // 089°59'60.0" -> 090°00'00.0"; a second such word gives no second warning.
  const GsiImport g = parse_ok(
      "*110001+00000000000000P1 21.004+0000000001959600 22.004+0000000008959600 "
      "31..08+0000000001000000 \n");
  ASSERT_EQ(g.observations.size(), 1u);
  EXPECT_NEAR(g.observations[0].observation.hz_deg, 20.0, 1e-12);
  EXPECT_NEAR(g.observations[0].observation.v_deg, 90.0, 1e-12);
  std::size_t n = 0;
  for (const auto& w : g.warnings) n += w.message.find("60.0") != std::string::npos;
  EXPECT_EQ(n, 1u);
}

TEST(GsiImport, Wi19TimeWithWi17Date) {
  // WI 17 DDMMYYYY in the station block, WI 19 MMDDhhmm per observation.
  const GsiImport g = parse_ok(
      "*110001+000000000000STN1 17....+0000000018122026 84..10+0000000000001000 \n"
      "*110002+00000000000000P1 19....+0000000012181015 21.003+0000000001000000 "
      "22.003+0000000009000000 31..08+0000000001000000 \n");
  ASSERT_EQ(g.observations.size(), 1u);
  ASSERT_TRUE(g.observations[0].observation.utc_ns.has_value());
  EXPECT_EQ(*g.observations[0].observation.utc_ns,
            (1'797'552'000LL + (10 * 60 + 15) * 60) * 1'000'000'000LL);
}

// Found by fuzz_gsi: a year outside 1970-2199 overflowed int64 nanoseconds. It is now a
// warning and the block keeps no time.
TEST(GsiImport, YearOutsideTheTimeRangeIsAWarning) {
  const GsiImport g = parse_ok(
      "*561.00+0000000000001812 562.00+0000000000000000 \n"
      "*110002+00000000000000P1 560.00+0000000000101500 21.003+0000000001000000 "
      "22.003+0000000009000000 31..08+0000000001000000 \n");
  ASSERT_EQ(g.observations.size(), 1u);
  EXPECT_TRUE(g.observations[0].observation.utc_ns.has_value());  // 1970, warned
  bool year_warning = false;
  for (const auto& w : g.warnings) year_warning |= w.message.find("1970-2199") != std::string::npos;
  EXPECT_TRUE(year_warning);
  EXPECT_EQ(g.observations[0].observation.utc_ns.value() / 1'000'000'000LL % 86400,
            (10 * 60 + 15) * 60);
}

}  // namespace
}  // namespace plumb::model
