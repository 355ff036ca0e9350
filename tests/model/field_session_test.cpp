// SPDX-License-Identifier: Apache-2.0
// Field-session computation (field_session.hpp, docs/calibration.md): grouping by block times
// and by marks, per-position attitude and settled-window statistics, gates, converters.
#include "plumb/model/field_session.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

#include "field_sim.hpp"
#include "plumb/model/calibration.hpp"
#include "plumb/reading.hpp"

namespace plumb::model {
namespace {

using testsim::SimOptions;
using testsim::SimSession;
using testsim::Truth;

const Truth kTruth{0.8, 0.05, -0.12};

SimSession noise_free(SimOptions o = {}) {
  o.precision = {0.0, 0.0, 0.0};
  o.sensor_noise_deg = 0.0;
  std::mt19937_64 rng(7);
  return testsim::simulate(kTruth, o, rng);
}

FieldSessionTable compute_ok(const SimSession& s, const FieldSessionOptions& o = {}) {
  auto t = compute_field_session(s.file, s.marks, s.readings, o);
  EXPECT_TRUE(t.has_value()) << (t ? "" : t.error().message);
  return t ? *t : FieldSessionTable{};
}

bool has_flag(const PositionRow& r, PositionFlag f) {
  for (const auto& n : r.flags)
    if (n.flag == f) return true;
  return false;
}

TEST(FieldSession, GsiWithBlockTimesGroupsByTimesAndRecoversTheAttitudes) {
  const SimSession s = noise_free();
  const std::string gsi = testsim::to_gsi16(s.file, true);
  auto t =
      compute_field_session(gsi, "job.gsi", ObservationFormat::auto_detect, s.marks, s.readings);
  ASSERT_TRUE(t.has_value()) << t.error().message;
  EXPECT_EQ(t->grouping, GroupingRule::file_times);
  EXPECT_EQ(t->format, ObservationFormat::gsi);
  ASSERT_TRUE(t->clock_offset_s.has_value());
  EXPECT_NEAR(*t->clock_offset_s, -70.0, 1.0);  // group mean 50 s after start, mark at 120 s
  ASSERT_EQ(t->positions.size(), 14u);
  for (std::size_t k = 0; k < 14; ++k) {
    const PositionRow& r = t->positions[k];
    SCOPED_TRACE(k);
    ASSERT_TRUE(r.usable()) << (r.flags.empty() ? "" : r.flags[0].message);
    EXPECT_EQ(r.method, "three_prism");
    EXPECT_EQ(r.n_observations, 6u);
    // GSI quantisation: 1e-5 deg angles, 0.01 mm distances over 1 m spacing.
    EXPECT_NEAR(r.geodetic_pitch_deg, s.attitudes[k].beta_deg, 2e-4);
    EXPECT_NEAR(r.geodetic_roll_deg, s.attitudes[k].gamma_deg, 2e-4);
    EXPECT_EQ(r.n_used, 60u);
    EXPECT_EQ(r.n_window, 60u);
    EXPECT_TRUE(r.flags.empty()) << r.flags[0].message;
    ASSERT_TRUE(r.temperature_c.has_value());
    EXPECT_DOUBLE_EQ(*r.temperature_c, 10.0);
  }
}

TEST(FieldSession, WithoutTimesGroupsByThePointingSequenceAndTheMarks) {
  const SimSession s = noise_free();
  const std::string gsi = testsim::to_gsi16(s.file, false);
  auto t = compute_field_session(gsi, "job.gsi", ObservationFormat::gsi, s.marks, s.readings);
  ASSERT_TRUE(t.has_value()) << t.error().message;
  EXPECT_EQ(t->grouping, GroupingRule::marks);
  EXPECT_FALSE(t->clock_offset_s.has_value());
  EXPECT_NE(t->grouping_note.find("pointing sequence"), std::string::npos);
  ASSERT_EQ(t->positions.size(), 14u);
  for (const auto& r : t->positions) EXPECT_EQ(r.n_observations, 6u);
  EXPECT_NEAR(t->positions[3].geodetic_pitch_deg, s.attitudes[3].beta_deg, 2e-4);
}

TEST(FieldSession, GroupsMustMatchTheMarksOneToOne) {
  const SimSession s = noise_free();
  std::vector<std::int64_t> marks(s.marks.begin(), s.marks.end() - 1);
  auto t = compute_field_session(s.file, marks, s.readings);
  ASSERT_FALSE(t.has_value());
  EXPECT_NE(t.error().message.find("14 groups by its block times"), std::string::npos)
      << t.error().message;
  EXPECT_NE(t.error().message.find("13 marks"), std::string::npos) << t.error().message;
  // Without times: the sequence rule, named in the message.
  ObservationFile f = s.file;
  for (auto& o : f.observations) o.utc_ns.reset();
  f.times_in_file = false;
  auto u = compute_field_session(f, marks, s.readings);
  ASSERT_FALSE(u.has_value());
  EXPECT_NE(u.error().message.find("pointing sequence"), std::string::npos) << u.error().message;
}

TEST(FieldSession, DifferencesAreTheMountingModel) {
  // With psi = 0 the differences are the offsets (additive model, in angle space to < 0.5 % of k).
  SimOptions o;
  Truth tr{0.0, 0.05, -0.12};
  o.precision = {0, 0, 0};
  o.sensor_noise_deg = 0.0;
  std::mt19937_64 rng(3);
  const SimSession s = testsim::simulate(tr, o, rng);
  const FieldSessionTable t = compute_ok(s);
  for (const auto& r : t.positions) {
    EXPECT_NEAR(r.diff_pitch_deg(), -0.05, 5e-4);  // k_beta = -k_x
    EXPECT_NEAR(r.diff_roll_deg(), -0.12, 5e-4);   // k_gamma = k_y
  }
  // The estimator on the converted sessions recovers the offsets.
  auto rep = estimate_calibration(to_calibration_sessions(t));
  ASSERT_TRUE(rep.has_value()) << rep.error().message;
  EXPECT_NEAR(rep->mounting.offset_x_deg, 0.05, 1e-6);
  EXPECT_NEAR(rep->mounting.offset_y_deg, -0.12, 1e-6);
}

TEST(FieldSession, MovementIsExcludedAndASpreadFlagsTheMove) {
  SimSession s = noise_free();
  // Position 1: ten readings 0.5 deg off (the platform still moving) are excluded.
  std::size_t changed = 0;
  for (auto& r : s.readings)
    if (r.utc_ns <= s.marks[0] && r.utc_ns > s.marks[0] - 10'000'000'000LL) {
      r.x_deg += 0.5;
      ++changed;
    }
  ASSERT_EQ(changed, 10u);
  // Position 2: a slow drift of 0.06 deg over the window: within the movement limit of
  // 5 x 0.01, but its std is above the noise class.
  for (auto& r : s.readings)
    if (r.utc_ns <= s.marks[1] && r.utc_ns >= s.marks[1] - 59'000'000'000LL)
      r.y_deg +=
          0.06 * static_cast<double>(r.utc_ns - (s.marks[1] - 59'000'000'000LL)) / 59e9 - 0.03;
  // Position 3: bad quality readings are not used.
  for (auto& r : s.readings)
    if (r.utc_ns <= s.marks[2] && r.utc_ns > s.marks[2] - 40'000'000'000LL)
      r.quality = kQualityJump;
  const FieldSessionTable t = compute_ok(s);
  const auto& p1 = t.positions[0];
  EXPECT_EQ(p1.n_moving, 10u);
  EXPECT_EQ(p1.n_used, 50u);
  EXPECT_FALSE(has_flag(p1, PositionFlag::platform_moved));
  EXPECT_TRUE(has_flag(t.positions[1], PositionFlag::platform_moved));
  EXPECT_GT(t.positions[1].measured_roll_std_deg, 0.01);
  EXPECT_EQ(t.positions[2].n_bad_quality, 40u);
  EXPECT_EQ(t.positions[2].n_used, 20u);
  EXPECT_TRUE(has_flag(t.positions[2], PositionFlag::readings_excluded));
  // Gates: the flags are failures unless overridden.
  auto g = failed_gates(t);
  ASSERT_EQ(g.size(), 2u);
  EXPECT_EQ(g[0].flag, "platform_moved");
  EXPECT_EQ(*g[0].position, 1u);
  EXPECT_NE(g[0].message.find("position 2: platform_moved"), std::string::npos);
  const std::string over[] = {"platform_moved", "readings_excluded"};
  EXPECT_TRUE(failed_gates(t, over).empty());
}

TEST(FieldSession, WindowPlacement) {
  SimSession s = noise_free();
  FieldSessionOptions o;
  o.window_s = 30.0;
  o.placement = WindowPlacement::centered;
  const FieldSessionTable t = compute_ok(s, o);
  EXPECT_EQ(t.positions[0].window_end_utc_ns - t.positions[0].window_start_utc_ns,
            30'000'000'000LL);
  EXPECT_EQ(t.positions[0].n_window, 16u);  // readings at mark-15 s .. mark (1 Hz)
  o.placement = WindowPlacement::after;
  const FieldSessionTable a = compute_ok(s, o);
  EXPECT_EQ(a.positions[0].n_window, 1u);  // only the reading at the mark itself
}

TEST(FieldSession, FaceRepeatAndPrismChecks) {
  SimSession s = noise_free();
  // Position 1: face II of P2 off by 20" in Hz (limit 3 sigma sqrt2 = 8.5").
  for (auto& o : s.file.observations)
    if (o.line <= 6 && o.point == "P2" && o.face == 2) o.hz_deg += 20.0 / 3600.0;
  // Position 2: P3 pointed twice on face I, 30" apart in V.
  FileObservation rep;
  for (const auto& o : s.file.observations)
    if (o.line > 6 && o.line <= 12 && o.point == "P3" && o.face == 1) rep = o;
  rep.v_deg += 30.0 / 3600.0;
  rep.line = 100;
  // Insert right after the original (keeps the group, time inside the group).
  for (std::size_t i = 0; i < s.file.observations.size(); ++i)
    if (s.file.observations[i].line > 6 && s.file.observations[i].point == "P3" &&
        s.file.observations[i].face == 1) {
      s.file.observations.insert(s.file.observations.begin() + static_cast<long>(i) + 1, rep);
      break;
    }
  // Position 3: P3 never observed.
  std::erase_if(s.file.observations, [](const FileObservation& o) {
    return o.line > 12 && o.line <= 18 && o.point == "P3";
  });
  FieldSessionOptions opt;
  opt.precision = {};  // judge with 2" / 2 mm + 2 ppm
  const FieldSessionTable t = compute_ok(s, opt);
  EXPECT_TRUE(has_flag(t.positions[0], PositionFlag::face_disagreement));
  EXPECT_TRUE(has_flag(t.positions[1], PositionFlag::repeat_disagreement));
  EXPECT_TRUE(has_flag(t.positions[2], PositionFlag::missing_prism));
  EXPECT_TRUE(has_flag(t.positions[2], PositionFlag::no_attitude));
  EXPECT_FALSE(t.positions[2].usable());
  EXPECT_TRUE(t.positions[3].flags.empty());
  EXPECT_EQ(to_calibration_sessions(t).size(), 13u);
}

TEST(FieldSession, SigmaGateFollowsSpacingAndDistance) {
  SimOptions o;
  o.spacing_m = 0.2;  // the paper's platform at 10 m: ~0.04 deg > 0.01 deg
  o.precision = {0, 0, 0};
  std::mt19937_64 rng(5);
  const SimSession s = testsim::simulate(kTruth, o, rng);
  const FieldSessionTable t = compute_ok(s);  // sigma from the default 2" / 2 mm + 2 ppm
  ASSERT_TRUE(t.positions[0].has_geodetic);
  EXPECT_NEAR(t.positions[0].geodetic_pitch_sigma_deg, 0.04, 0.015);
  EXPECT_TRUE(has_flag(t.positions[0], PositionFlag::sigma_above_limit));
  FieldSessionOptions wide;
  wide.max_sigma_deg = 0.1;
  EXPECT_FALSE(has_flag(compute_ok(s, wide).positions[0], PositionFlag::sigma_above_limit));
}

// docs/calibration.md §5 "Geometry": spacing >= 0.079 x distance with level sights passes the
// 0.01 deg limit; prisms too close, a station too far or steep sights fail, and the message
// says which.
TEST(FieldSession, SigmaGateMessageSaysWhatGeometryToChange) {
  struct Case {
    double spacing_m, distance_m, height_m;
    bool fails;
    const char* says;
  };
  for (const auto& c :
       {Case{0.6, 5.0, -0.05, false, ""},  // 0.12 x distance, level sights
        Case{0.2, 10.0, -0.05, true,
             "(0.020 x distance), too close for the distance: 0.0100 deg "
             "needs at least 0.079 x distance (0.79 m here) with level sights"},
        Case{0.6, 15.0, -0.05, true, "x distance), too close for the distance: 0.0100 deg needs"},
        Case{0.6, 5.0, -0.6, true, "steep sights add the distance error: level the station"}}) {
    SCOPED_TRACE(std::to_string(c.spacing_m) + " m at " + std::to_string(c.distance_m) + " m, " +
                 std::to_string(c.height_m) + " m");
    SimOptions o;
    o.spacing_m = c.spacing_m;
    o.distance_m = c.distance_m;
    o.station_height_m = c.height_m;
    o.precision = {0, 0, 0};  // noise-free file; the sigma is predicted from the defaults
    std::mt19937_64 rng(5);
    const FieldSessionTable t = compute_ok(testsim::simulate(kTruth, o, rng));
    ASSERT_EQ(t.positions.size(), o.positions);
    for (const auto& p : t.positions) {
      ASSERT_TRUE(p.has_geodetic);
      const double worst = std::max(p.geodetic_pitch_sigma_deg, p.geodetic_roll_sigma_deg);
      EXPECT_EQ(has_flag(p, PositionFlag::sigma_above_limit), c.fails) << worst;
      if (!c.fails) continue;
      for (const auto& n : p.flags) {
        if (n.flag != PositionFlag::sigma_above_limit) continue;
        EXPECT_NE(n.message.find(c.says), std::string::npos) << n.message;
        EXPECT_NE(n.message.find("docs/calibration.md"), std::string::npos) << n.message;
        if (c.height_m > -0.1) {
          EXPECT_EQ(n.message.find("steep"), std::string::npos) << n.message;
        } else {
          EXPECT_EQ(n.message.find("too close"), std::string::npos) << n.message;
        }
      }
    }
  }
}

TEST(FieldSession, LayoutUsesTheRigidFit) {
  const SimSession s = noise_free();
  FieldSessionOptions o;
  o.layout = testsim::layout(1.0);
  const FieldSessionTable t = compute_ok(s, o);
  EXPECT_EQ(t.positions[0].method, "least_squares");
  EXPECT_NEAR(t.positions[0].geodetic_pitch_deg, s.attitudes[0].beta_deg, 1e-7);
  EXPECT_GT(t.positions[0].geodetic_pitch_sigma_deg, 0.0);
}

TEST(FieldSession, TiltSpreadGateSaysHowMuchIsNeeded) {
  SimOptions o;
  o.tilt_range_deg = 0.01;
  o.precision = {0, 0, 0};
  std::mt19937_64 rng(9);
  const SimSession s = testsim::simulate(kTruth, o, rng);
  const FieldSessionTable t = compute_ok(s);
  EXPECT_FALSE(t.spread.ok);
  EXPECT_NEAR(t.spread.required_min_deg, 3 * std::hypot(0.0079, 0.01), 0.01);
  EXPECT_NE(t.spread.message.find("needs a spread above"), std::string::npos) << t.spread.message;
  auto g = failed_gates(t);
  ASSERT_FALSE(g.empty());
  EXPECT_EQ(g.back().flag, "tilt_spread_too_small");
  EXPECT_FALSE(g.back().position.has_value());
  EXPECT_TRUE(compute_ok(noise_free()).spread.ok);
}

TEST(FieldSession, UnmatchedGroupIsFlagged) {
  SimSession s = noise_free();
  s.marks[4] += 1000'000'000'000LL;  // 1000 s later than its group
  // keep marks increasing: positions are 600 s apart, so shift every later one too
  for (std::size_t k = 5; k < s.marks.size(); ++k) s.marks[k] += 1000'000'000'000LL;
  for (auto& r : s.readings)
    if (r.utc_ns > s.marks[3] + 60'000'000'000LL) r.utc_ns += 1000'000'000'000LL;
  const FieldSessionTable t = compute_ok(s);
  // The median offset follows the majority (10 of 14 moved): the first four do not match.
  std::size_t unmatched = 0;
  for (const auto& r : t.positions) unmatched += has_flag(r, PositionFlag::unmatched_group);
  EXPECT_EQ(unmatched, 4u);
}

TEST(FieldSession, SolveCsvIsWhatCalibSolveReads) {
  const FieldSessionTable t = compute_ok(noise_free());
  const std::string csv = to_solve_csv(t);
  const std::string header =
      "session,measured_pitch_deg,measured_roll_deg,geodetic_pitch_deg,geodetic_roll_deg,"
      "geodetic_pitch_sigma_deg,geodetic_roll_sigma_deg,measured_pitch_std_deg,"
      "measured_roll_std_deg,temperature_c\n";
  ASSERT_EQ(csv.substr(0, header.size()), header);
  std::size_t lines = 0;
  for (char c : csv) lines += c == '\n';
  EXPECT_EQ(lines, 15u);
  EXPECT_EQ(csv.substr(header.size(), 2), "1,");
}

TEST(FieldSession, JsonRoundTripsWithStableKeys) {
  SimSession s = noise_free();
  s.readings[5].quality = kQualityJump;
  const FieldSessionTable t = compute_ok(s);
  const std::string j = to_json(t);
  for (const char* key :
       {"\"grouping\":\"file_times\"", "\"geodetic_pitch_deg\"", "\"geodetic_roll_deg\"",
        "\"measured_pitch_deg\"", "\"measured_roll_deg\"", "\"diff_pitch_deg\"",
        "\"diff_roll_deg\"", "\"geodetic_pitch_sigma_deg\"", "\"n\"", "\"flags\"", "\"spread\"",
        "\"temperature_c\""})
    EXPECT_NE(j.find(key), std::string::npos) << key;
  auto back = field_session_from_json(j);
  ASSERT_TRUE(back.has_value()) << back.error().message;
  EXPECT_EQ(to_json(*back), j);
  EXPECT_EQ(to_solve_csv(*back), to_solve_csv(t));
  EXPECT_FALSE(field_session_from_json("{\"grouping\":1}").has_value());
  EXPECT_FALSE(field_session_from_json("not json").has_value());
}

TEST(FieldSession, InvalidInputsAreErrors) {
  const SimSession s = noise_free();
  const std::vector<std::int64_t> none;
  EXPECT_FALSE(compute_field_session(s.file, none, s.readings).has_value());
  std::vector<std::int64_t> back(s.marks.begin(), s.marks.end());
  std::swap(back[0], back[1]);
  auto r = compute_field_session(s.file, back, s.readings);
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.error().message.find("not increasing"), std::string::npos);
  FieldSessionOptions o;
  o.window_s = 0;
  EXPECT_FALSE(compute_field_session(s.file, s.marks, s.readings, o).has_value());
  EXPECT_FALSE(
      compute_field_session("", "x.csv", ObservationFormat::csv, s.marks, s.readings).has_value());
}

TEST(ObservationCsv, ColumnsTimesAndWarnings) {
  const std::string csv =
      "\xEF\xBB\xBF# comment\r\n"
      "point,hz_gon,v_gon,s_m,time_utc,setup\r\n"
      "P1,100,100,10.0,2026-12-18T10:15:00Z,0\r\n"
      "P2,300,300,10.2,2026-12-18T10:15:20.5Z,0\r\n"
      "P9,10,100,0,,1\r\n";
  auto f = parse_observation_file(csv, "obs.csv", ObservationFormat::auto_detect);
  ASSERT_TRUE(f.has_value()) << f.error().message;
  EXPECT_EQ(f->format, ObservationFormat::csv);
  ASSERT_EQ(f->observations.size(), 2u);
  EXPECT_EQ(f->observations[0].line, 3u);
  EXPECT_DOUBLE_EQ(f->observations[0].hz_deg, 90.0);
  EXPECT_EQ(f->observations[1].face, 2);
  EXPECT_DOUBLE_EQ(f->observations[1].v_deg, 270.0);
  EXPECT_EQ(*f->observations[1].utc_ns,
            (1'797'552'000LL + 36900 + 20) * 1'000'000'000LL + 500'000'000LL);
  ASSERT_EQ(f->warnings.size(), 1u);
  EXPECT_EQ(f->warnings[0].line, 5u);
  EXPECT_TRUE(f->times_in_file);
  auto bad = parse_observation_csv("prism,hz_deg,v_deg,s_m\nP1,abc,90,10\n", "b.csv");
  ASSERT_FALSE(bad.has_value());
  EXPECT_NE(bad.error().message.find("b.csv:2: column 'hz_deg'"), std::string::npos)
      << bad.error().message;
  // Found by fuzz_observation_csv: times outside 1970-2199 overflowed; now parse errors.
  EXPECT_FALSE(
      parse_observation_csv("prism,hz,v,s,time_utc\nP1,1,90,10,0000-01-01T00:00:00Z\n", "y.csv")
          .has_value());
  EXPECT_FALSE(
      parse_observation_csv("prism,hz,v,s,utc_ns\nP1,1,90,10,-9223372036854775807\n", "n.csv")
          .has_value());
  // A syntax error of a row names the file and line (plumb/csv_records.hpp splits the rows).
  auto quote = parse_observation_csv("prism,hz_deg,v_deg,s_m\n\"P1,1,90,10\n", "q.csv");
  ASSERT_FALSE(quote.has_value());
  EXPECT_EQ(quote.error().message, "q.csv:2: unterminated quoted cell");
  auto nohz = parse_observation_csv("prism,v_deg,s_m\n", "c.csv");
  ASSERT_FALSE(nohz.has_value());
  EXPECT_NE(nohz.error().message.find("c.csv:1:"), std::string::npos);
}

}  // namespace
}  // namespace plumb::model
