// SPDX-License-Identifier: Apache-2.0
// Field calibration session: a technician's total-station file plus the daemon's marks and
// raw readings -> one row per platform position (geodetic and measured pitch/roll, sigmas,
// flags), quality gates, and converters to the estimator (calibration.hpp), to the CSV that
// `plumbctl calib solve FILE` reads, and to a JSON table with stable keys.
//
// The computation (grouping rules, settled window, movement rule, gates and their defaults)
// is defined in docs/calibration.md; the file formats in docs/gsi.md (Leica GSI, block
// times) and docs/calibration.md "Observation CSV". Signs: docs/conventions.md §3-§4 (pitch,
// roll = beta, gamma of the paper; measured pitch/roll from the mapped sensor X, Y).
//
// Pure computation: text and numbers in, values out; no I/O, no logging, no clock.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "plumb/model/apply.hpp"
#include "plumb/model/calibration.hpp"
#include "plumb/model/geometry.hpp"
#include "plumb/model/observation.hpp"
#include "plumb/result.hpp"

namespace plumb::model {

// ---- Observation files (GSI-8/16 or CSV) -------------------------------------------------

enum class ObservationFormat { auto_detect, gsi, csv };
const char* to_string(ObservationFormat f) noexcept;
// "auto", "gsi", "csv" (case-sensitive); nullopt otherwise.
std::optional<ObservationFormat> observation_format_from_string(std::string_view s) noexcept;

// One polar observation as recorded (face II NOT reduced: v_deg in [180, 360) is face II).
struct FileObservation {
  std::size_t line = 0;                // 1-based line in the file
  std::string point;                   // point id (GSI WI 11, CSV `prism`/`point`)
  double hz_deg = 0.0;                 // horizontal direction, [0, 360)
  double v_deg = 0.0;                  // zenith angle, (0, 360)
  double s_m = 0.0;                    // slope distance, > 0
  int face = 1;                        // 1 or 2 (docs/gsi.md "Faces")
  std::optional<std::int64_t> utc_ns;  // time recorded in the file for this pointing
  std::size_t setup = 0;               // 0-based instrument setup (station blocks separate)
};

struct FileWarning {
  std::size_t line = 0;  // 0 when the warning concerns the whole file
  std::string message;
};

struct ObservationFile {
  ObservationFormat format = ObservationFormat::gsi;  // resolved (never auto_detect)
  std::vector<FileObservation> observations;
  std::vector<FileWarning> warnings;  // skipped blocks, carried DMS seconds, ...
  std::size_t setups = 0;             // number of instrument setups seen
  bool times_in_file = false;         // every observation has utc_ns
};

// Parses a whole file. auto_detect: GSI when the name ends in .gsi/.GSI or the first data
// line starts like a GSI word (`*11`, `11...`, digits + '.'/digits + sign at position 7),
// CSV otherwise. Errors (parse_error) name the file and line: "NAME:LINE: ...". A file with
// no observation is not an error here (observations is empty); callers decide.
Result<ObservationFile> parse_observation_file(std::string_view bytes, std::string_view name,
                                               ObservationFormat format);

// The CSV observation format alone (docs/calibration.md "Observation CSV").
Result<ObservationFile> parse_observation_csv(std::string_view bytes, std::string_view name);

// To the model's Observation (utc_ns kept, face II kept as recorded).
std::vector<Observation> to_observations(std::span<const FileObservation> obs);

// ---- Session input -----------------------------------------------------------------------

// One raw reading kept by the daemon for the session, already axis-mapped (conventions §4).
struct SessionReading {
  std::int64_t utc_ns = 0;
  double x_deg = 0.0;  // sensor X after mapping
  double y_deg = 0.0;  // sensor Y after mapping
  std::optional<double> temperature_c;
  std::uint32_t quality = 0;  // plumb::QualityFlag bits; kQualityBadMask readings are unused
};

// Where the settled window lies relative to the position's time (its mark).
enum class WindowPlacement { before, centered, after };
const char* to_string(WindowPlacement p) noexcept;

struct FieldSessionOptions {
  // Instrument precision (1-sigma) for the attitude sigma and the face/repeat checks.
  InstrumentPrecision precision{};
  // Circle orientation; only alpha depends on it (conventions §3).
  std::optional<double> omega_deg;
  // Prism layout in the platform frame: when given, the least-squares rigid fit
  // (rigid_fit.hpp) replaces the three-prism method.
  std::optional<std::vector<LayoutPoint>> layout;

  SensorType sensor_type = SensorType::asin_type;

  // Settled window: `window_s` seconds placed relative to the mark (docs/calibration.md
  // "Settled window"): before = [mark - window_s, mark], centered, after.
  double window_s = 60.0;
  WindowPlacement placement = WindowPlacement::before;
  // Movement rule (docs/calibration.md "Movement rule"): a reading farther than
  // movement_k * sensor_noise_deg from the window's median on either axis is excluded.
  double movement_k = 5.0;

  // Sensor noise class: 1-sigma of one reading (deg). Gate: window std above it = moved.
  double sensor_noise_deg = 0.01;

  // Gate: predicted 1-sigma of geodetic pitch or roll above this (deg). Default 0.01 deg:
  // the paper's conclusion (§5) that the calibration must reach the 0.01 deg class of the
  // inclinometer (docs/calibration.md "Gates").
  double max_sigma_deg = 0.01;
  // Face I/II and repeated-pointing agreement: k sigma of the difference (default 3).
  double agreement_k = 3.0;
  // Grouping by file times: a gap longer than this between consecutive observations starts
  // a new group; a group whose time (after the median clock offset) is farther than
  // mark_tolerance_s from its mark is flagged unmatched_group.
  double group_gap_s = 120.0;
  double mark_tolerance_s = 300.0;
  // Tilt-spread gate: spread_min must exceed spread_factor * per-position noise (the same
  // factor as the estimator's yaw estimability, calibration.hpp).
  double spread_factor = 3.0;
};

// ---- Result ------------------------------------------------------------------------------

enum class GroupingRule { file_times, marks };
const char* to_string(GroupingRule r) noexcept;

// Quality flags (stable strings in the JSON, docs/calibration.md "Gates").
enum class PositionFlag {
  sigma_above_limit,    // predicted geodetic pitch/roll sigma > max_sigma_deg
  platform_moved,       // inclinometer std in the window > sensor_noise_deg
  face_disagreement,    // face I/II of a prism differ by more than agreement_k sigma
  repeat_disagreement,  // repeated same-face pointings differ by more than agreement_k sigma
  missing_prism,        // a prism of the method (P1-P3 or the layout) not observed
  unmatched_group,      // the group's time is not near its mark
  no_attitude,          // geodetic attitude could not be computed (see attitude_error)
  no_readings,          // no usable reading in the settled window
  readings_excluded,    // more than half of the window's readings excluded (movement/bad)
};
const char* to_string(PositionFlag f) noexcept;
std::optional<PositionFlag> position_flag_from_string(std::string_view s) noexcept;

struct FlagNote {
  PositionFlag flag;
  std::string message;  // for a technician: what, how much, against which limit
};

struct PositionRow {
  std::size_t index = 0;  // 0-based position (= mark index)
  std::string id;         // "1", "2", ... (the estimator's session label)
  std::int64_t mark_utc_ns = 0;
  std::optional<std::int64_t> file_time_utc_ns;  // group's mean file time (file_times rule)
  std::size_t first_line = 0, last_line = 0;     // file lines of the group
  std::size_t n_observations = 0;

  // Geodetic (total station), conventions §3.
  bool has_geodetic = false;
  std::string method;  // "three_prism" or "least_squares"
  double geodetic_alpha_deg = 0.0;
  double geodetic_pitch_deg = 0.0;
  double geodetic_roll_deg = 0.0;
  double geodetic_pitch_sigma_deg = 0.0;
  double geodetic_roll_sigma_deg = 0.0;
  std::string attitude_error;  // why has_geodetic is false

  // Inclinometer in the settled window, in the pitch/roll convention (conventions §4).
  std::int64_t window_start_utc_ns = 0, window_end_utc_ns = 0;
  std::size_t n_window = 0;  // readings in the window
  std::size_t n_used = 0;    // after excluding bad quality and movement
  std::size_t n_bad_quality = 0;
  std::size_t n_moving = 0;
  double measured_pitch_deg = 0.0;
  double measured_roll_deg = 0.0;
  double measured_pitch_std_deg = 0.0;  // sample (n-1) std of the used readings
  double measured_roll_std_deg = 0.0;
  std::optional<double> temperature_c;  // mean over used readings that carry one

  std::vector<FlagNote> flags;

  [[nodiscard]] bool usable() const noexcept { return has_geodetic && n_used > 0; }
  // geodetic - measured (conventions §6)
  [[nodiscard]] double diff_pitch_deg() const noexcept {
    return geodetic_pitch_deg - measured_pitch_deg;
  }
  [[nodiscard]] double diff_roll_deg() const noexcept {
    return geodetic_roll_deg - measured_roll_deg;
  }
};

// A session-level gate (tilt spread).
struct SpreadCheck {
  bool ok = false;
  double spread_min_deg = 0.0;  // measured tilt spread, least-spread direction
  double spread_max_deg = 0.0;
  double noise_deg = 0.0;         // per-position noise used (geodetic sigma + sensor noise)
  double required_min_deg = 0.0;  // spread_factor * noise_deg
  std::string message;
};

struct FieldSessionTable {
  GroupingRule grouping = GroupingRule::marks;
  std::string grouping_note;  // e.g. "14 groups from block times (gap > 120 s), clock offset"
  std::optional<double> clock_offset_s;  // file time - mark time (median), file_times rule
  ObservationFormat format = ObservationFormat::gsi;
  std::vector<FileWarning> file_warnings;
  std::vector<PositionRow> positions;  // one per mark, mark order
  SpreadCheck spread;
};

// The whole computation. Errors (invalid_argument / parse_error, message names the reason):
// unparsable file, no observation, no marks, marks not increasing, groups not one-to-one
// with the marks ("file has 13 groups (block times), session has 14 marks"), invalid options.
Result<FieldSessionTable> compute_field_session(std::string_view file_bytes,
                                                std::string_view file_name,
                                                ObservationFormat format,
                                                std::span<const std::int64_t> marks_utc_ns,
                                                std::span<const SessionReading> readings,
                                                const FieldSessionOptions& options = {});

// The same from an already parsed file.
Result<FieldSessionTable> compute_field_session(const ObservationFile& file,
                                                std::span<const std::int64_t> marks_utc_ns,
                                                std::span<const SessionReading> readings,
                                                const FieldSessionOptions& options = {});

// ---- Gates -------------------------------------------------------------------------------

// Every gate that fails, as "position 3: platform_moved: ..." lines, plus the spread gate
// ("session: tilt_spread_too_small: ..."). Empty = all gates pass. `overridden` lists flags
// the technician overrode (position flags by name, or "tilt_spread_too_small"); those are
// not returned. The caller records the override with the calibration.
struct GateFailure {
  std::optional<std::size_t> position;  // nullopt for the session-level spread gate
  std::string flag;                     // to_string(PositionFlag) or "tilt_spread_too_small"
  std::string message;
};
std::vector<GateFailure> failed_gates(const FieldSessionTable& table,
                                      std::span<const std::string> overridden = {});

// ---- Converters --------------------------------------------------------------------------

// Usable positions as estimator sessions (ids "1".."N" by position), with the sigma columns.
std::vector<CalibrationSession> to_calibration_sessions(const FieldSessionTable& table);

// Exactly the CSV `plumbctl calib solve FILE` reads (cli/calib_cmd.cpp): header
// session,measured_pitch_deg,measured_roll_deg,geodetic_pitch_deg,geodetic_roll_deg,
// geodetic_pitch_sigma_deg,geodetic_roll_sigma_deg,measured_pitch_std_deg,measured_roll_std_deg
// (+ temperature_c when every usable position has one), usable positions only, 9 decimals.
std::string to_solve_csv(const FieldSessionTable& table);

// JSON object with stable keys (docs/calibration.md "JSON table"): grouping, grouping_note,
// clock_offset_s, format, warnings, spread{...}, positions[{position, id, mark_utc_ns,
// geodetic_pitch_deg, geodetic_roll_deg, measured_pitch_deg, measured_roll_deg,
// diff_pitch_deg, diff_roll_deg, geodetic_pitch_sigma_deg, geodetic_roll_sigma_deg,
// measured_pitch_std_deg, measured_roll_std_deg, n, temperature_c, flags[...], ...}].
std::string to_json(const FieldSessionTable& table);

// Reads to_json's output back (the daemon stores the JSON and solves later).
Result<FieldSessionTable> field_session_from_json(std::string_view json);

}  // namespace plumb::model
