// SPDX-License-Identifier: Apache-2.0
// plumbsim's calibration rig: a sensor platform tilted through a list of positions, its prisms
// observed by a simulated total station (forward model only, with the instrument's noise).
//
// The maths is the simulator's own (it does not use model/, so it checks model/ and the
// importer independently). Frames and signs are docs/conventions.md §2-§4:
// - topocentric triples (N, E, U), left-handed, U up the instrument's plumb line;
// - a prism at platform coordinates p (PT frame: origin P1, +N_PT towards P2, P3 at E_PT > 0)
//   is at x = x_pivot + R (p - p_pivot), R = Rz(alpha) Ry(beta) Rx(gamma) (paper eq. 1);
// - beta (pitch) > 0 when the +N_PT end is lower, gamma (roll) > 0 when the +E_PT end is
//   higher; the platform's axis tilts (the readings of a perfectly mounted asin-type sensor,
//   conventions §4) are sin X_P = -sin(beta), sin Y_P = cos(beta) sin(gamma);
// - the instrument sees a point x (relative to its trunnion axis) at azimuth
//   A = atan2(E, N), zenith angle z = atan2(hypot(N, E), U), slope distance |x|
//   (the inverse of eq. 3), and writes Hz = A - omega; face II is Hz + 180, V = 360 - z.
// The sensor on the platform is the scenario sensor named by the block, read through the
// scenario's mounting (scenario.hpp) with the platform in place of the tower.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <mutex>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "plumb/result.hpp"

namespace plumb::sim {

using Neu = std::array<double, 3>;  // (N, E, U) metres

// One platform position of the rig (sim/README.md "Calibration rig").
struct RigPosition {
  double beta_deg = 0.0;                // pitch, conventions §3
  double gamma_deg = 0.0;               // roll
  std::optional<double> settle_s;       // default: the block's settle_s
  std::optional<double> temperature_c;  // sensor temperature at this position
};

struct RigPrism {
  std::string id;  // GSI point id (WI 11), e.g. "P1"
  Neu p_m{};       // platform coordinates
};

enum class TimeWords : std::uint8_t { none, wi19, wi560 };  // GSI block times
enum class RigAdvance : std::uint8_t { timed, command };
enum class GsiAngleUnit : std::uint8_t { gon, deg, dms };  // unit codes 2, 3, 4

struct CalibrationSpec {
  std::string sensor;  // id of a scenario sensor (its mount is the truth)
  RigAdvance advance = RigAdvance::timed;
  double start_s = 2.0;                // timed: first move starts this long after start
  double move_s = 3.0;                 // move phase (with motion) before each position
  double settle_s = 5.0;               // platform still, before the prisms are observed
  double pointing_s = 1.0;             // time per pointing (one prism, one face)
  double hold_s = 5.0;                 // timed: after the last pointing, before the next move
  double motion_amplitude_deg = 0.05;  // wobble during a move
  double motion_period_s = 0.7;
  double alpha_deg = 30.0;  // platform yaw: azimuth of N_PT
  RigPosition home;         // where the platform rests before the first move
  std::vector<RigPosition> positions;
  std::vector<RigPrism> prisms;  // default: right angle, 0.2 m (docs/geodesy.md TV1 layout)
  std::optional<Neu> pivot_m;    // platform coordinates of the tilt axis (default:
                                 // the prisms' centroid)
  // Station: the instrument sees the pivot at this horizontal distance and azimuth, at
  // pivot_height_m above its trunnion axis (negative: below).
  double distance_m = 10.0;
  double azimuth_deg = 10.0;
  double pivot_height_m = -0.35;
  double omega_deg = 0.0;             // circle orientation: Hz = A - omega
  double instrument_height_m = 1.55;  // WI 88 (recorded only)
  double reflector_height_m = 0.0;    // WI 87 (recorded only)
  // Instrument precision (1 sigma), Leica TC802 (paper section 3): Hz and V each, and
  // distance a + b * s.
  double angle_sigma_arcsec = 2.0;
  double dist_sigma_mm = 2.0;
  double dist_sigma_ppm = 2.0;
  double index_error_arcsec = 0.0;  // added to both faces' V (cancels in the face mean)
  double collimation_arcsec = 0.0;  // +c / sin z on face I, -c / sin z on face II
  bool face_two = true;             // observe face II after face I (reverse prism order)
  TimeWords time_words = TimeWords::none;
  GsiAngleUnit angle_unit = GsiAngleUnit::dms;
  int distance_unit = 6;     // GSI unit code 0 (1 mm), 6 (0.1 mm) or 8 (0.01 mm)
  bool code_blocks = false;  // a code block (WI 41/42 "POS k") before each position
};

// Rotation of paper eq. 1, R = Rz(alpha) Ry(beta) Rx(gamma), as the product of the three
// elementary rotations (angles in degrees).
std::array<Neu, 3> rig_rotation(double alpha_deg, double beta_deg, double gamma_deg);

// One polar observation as the instrument records it.
struct PolarReading {
  std::string prism;
  int face = 1;  // 1 or 2
  double hz_deg = 0.0;
  double v_deg = 0.0;  // zenith angle as recorded (> 180 on face II)
  double s_m = 0.0;
  std::int64_t utc_ns = 0;
};

// Where each prism is (topocentric, relative to the instrument's trunnion axis) when the
// platform has attitude (spec.alpha_deg, beta, gamma).
std::vector<Neu> prism_positions(const CalibrationSpec& spec, double beta_deg, double gamma_deg);

// The noise-free face-I (and face-II when face == 2) reading of a topocentric point.
PolarReading polar_of(const Neu& x_m, double omega_deg, int face);

// The pointings of one position in observation order: face I P1..Pn, then (face_two) face
// II Pn..P1, each with the instrument's noise from `rng` (nullptr: noise-free; the
// index/collimation errors still apply). Times are left 0.
std::vector<PolarReading> observe_position(const CalibrationSpec& spec, double beta_deg,
                                           double gamma_deg, std::mt19937_64* rng);

// Platform axis tilts (deg) of an attitude: sin X_P = -sin(beta), sin Y_P = cos(beta) sin(gamma).
struct PlatformTilt {
  double x_deg = 0.0;
  double y_deg = 0.0;
  std::optional<double> temperature_c;
  int position = 0;  // 1-based position index, 0 = home
  bool moving = false;
};
PlatformTilt platform_tilt(double beta_deg, double gamma_deg);

// Checks a spec (positions, prisms, units, times) and fills the defaults (prisms, pivot).
Status validate(CalibrationSpec& spec);

// One event of the rig's timeline (printed by plumbsim as a JSON line).
struct RigEvent {
  std::string kind;  // "moving", "settled", "observed", "done"
  int position = 0;  // 1-based
  double t_s = 0.0;  // seconds since the rig started
};

// The running rig: its timeline, the platform state at any time and the job it observes.
// Thread-safe: the bus threads ask for the platform state while the program advances it.
class CalibrationRig {
 public:
  CalibrationRig(CalibrationSpec spec, std::uint64_t seed);

  // Starts the clock (t_s = 0 at this monotonic / UTC instant).
  void start(std::int64_t mono_ns, std::int64_t utc_ns);
  // Command mode: starts the next position's move at t_s (or when the previous position's
  // pointings end, if later). Returns the 1-based position, or 0 when none is left.
  int advance(double t_s);

  [[nodiscard]] double t_s_of_mono(std::int64_t mono_ns) const;
  [[nodiscard]] double t_s_of_utc(std::int64_t utc_ns) const;
  [[nodiscard]] std::int64_t utc_of_t_s(double t_s) const;
  [[nodiscard]] PlatformTilt state_at(double t_s) const;
  // Events whose time is known and <= t_s, in time order (all known with t_s = +inf).
  [[nodiscard]] std::vector<RigEvent> events_until(double t_s) const;
  // The pointings of every position whose observation has ended by t_s, with their times.
  [[nodiscard]] std::vector<PolarReading> job_until(double t_s) const;
  // The earliest known event time after t_s (NaN when none is scheduled).
  [[nodiscard]] double next_event_after(double t_s) const;
  [[nodiscard]] const CalibrationSpec& spec() const noexcept { return spec_; }
  [[nodiscard]] std::size_t positions() const noexcept { return spec_.positions.size(); }

  // Phase start times of position k (0-based), NaN while not scheduled.
  struct Schedule {
    double move_start_s = std::numeric_limits<double>::quiet_NaN();
    double settled_s = std::numeric_limits<double>::quiet_NaN();
    double observe_start_s = std::numeric_limits<double>::quiet_NaN();
    double observed_s = std::numeric_limits<double>::quiet_NaN();
  };
  [[nodiscard]] Schedule schedule(std::size_t k) const;

 private:
  void schedule_from(std::size_t k, double move_start_s);  // mu_ held

  CalibrationSpec spec_;
  std::vector<std::vector<PolarReading>> pointings_;  // per position, noisy, times relative
  mutable std::mutex mu_;
  std::vector<Schedule> sched_;
  std::size_t next_ = 0;  // command mode: next position to start
  std::int64_t start_mono_ns_ = 0;
  std::int64_t start_utc_ns_ = 0;
};

}  // namespace plumb::sim

namespace plumb::sim {
struct SensorSpec;
// The rig's truth as one JSON document (sim/README.md "Truth file"): the mounting, the
// offsets and yaw a calibration should find (calibration.hpp's k and psi), the station and
// layout, and each position's true attitude, axis tilts, noise-free sensor readings and
// phase times (those scheduled so far).
std::string rig_truth_json(const CalibrationRig& rig, const SensorSpec& sensor);
}  // namespace plumb::sim
