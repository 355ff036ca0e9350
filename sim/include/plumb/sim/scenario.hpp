// SPDX-License-Identifier: Apache-2.0
// plumbsim's description of a simulated tower: buses, sensors, true tilt, mounting, faults.
//
// The maths is self-contained (it does not use model/): the true tilt is given in the tower
// frame as axis tilts X_T, Y_T (docs/conventions.md §5), the sensor is mounted with yaw psi
// and an offset, and reads (conventions §4, §6 mounting model with the platform = tower)
//   [sin X, sin Y] = R2(-psi) [sin X_T, sin Y_T] + [sin offset_x, sin offset_y],
// so the correction a calibration should find is k = -[sin offset_x, sin offset_y] with the
// same psi. The device then reports its own axes (device_x/device_y mapping), with noise
// and the device's own quantisation.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace plumb::sim {

// A point of a scripted lean: at t_s seconds since start the lean adds x_deg, y_deg to
// X_T, Y_T; linear between points, held before the first and after the last.
struct LeanPoint {
  double t_s = 0.0;
  double x_deg = 0.0;
  double y_deg = 0.0;
};

// True tower tilt: every term is summed (static + drift + sway + daily thermal cycle + the
// scripted lean).
struct TiltScenario {
  double x_deg = 0.0;  // static X_T
  double y_deg = 0.0;  // static Y_T
  double drift_x_deg_per_h = 0.0;
  double drift_y_deg_per_h = 0.0;
  double sway_amplitude_deg = 0.0;  // wind sway: a sine along sway_direction_deg from x_T
  double sway_period_s = 8.0;
  double sway_direction_deg = 0.0;
  double thermal_amplitude_deg = 0.0;  // daily cycle along thermal_direction_deg
  double thermal_direction_deg = 0.0;
  double thermal_peak_hour_utc = 14.0;  // hour of day (UTC) of the maximum
  std::vector<LeanPoint> lean;          // a slow lean and its return, in compressed scenario time
};

// The scripted lean at t_s (linear between the points; none: zero).
LeanPoint lean_at(const std::vector<LeanPoint>& lean, double t_s) noexcept;

struct TemperatureScenario {
  double mean_c = 15.0;
  double amplitude_c = 0.0;  // daily cycle, peak at the tilt's thermal_peak_hour_utc
};

struct Mounting {
  double offset_x_deg = 0.0;
  double offset_y_deg = 0.0;
  double yaw_deg = 0.0;  // psi: from x_T to x_S, clockwise seen from above
  // Temperature drift of the zero offsets: each sensor axis reads
  // temp_coeff_*_deg_per_c * (T - temp_ref_c) degrees more (added after the mounting).
  double temp_coeff_x_deg_per_c = 0.0;
  double temp_coeff_y_deg_per_c = 0.0;
  double temp_ref_c = 20.0;
};

enum class FaultKind : std::uint8_t {
  none,
  no_reply,
  late_reply,
  crc_error,
  truncated,
  garbage,
  wrong_address,
  stuck_value,
  disconnect,  // bus-level: the pty goes away and comes back (a pulled USB adapter)
};
const char* to_string(FaultKind k) noexcept;
std::optional<FaultKind> parse_fault_kind(const std::string& text);
const std::vector<FaultKind>& all_fault_kinds();

// A scripted fault: active from start_s for duration_s (seconds since the simulator
// started), or, when start_request >= 0, for `count` requests to this sensor from that
// request index on.
struct ScriptedFault {
  FaultKind kind = FaultKind::none;
  double start_s = 0.0;
  double duration_s = 0.0;
  long start_request = -1;
  long count = 0;
};

struct RandomFaults {
  double probability = 0.0;  // per request
  std::vector<FaultKind> kinds;
};

struct SensorSpec {
  std::string id;
  std::string preset;  // a plumb driver name (witmotion-wt901c-485, bewis-lis344, ...)
  int address = -1;    // -1: the preset's default
  TiltScenario tilt;
  TemperatureScenario temperature;
  Mounting mount;
  std::optional<double> noise_deg;  // default: the preset's class (0.01 or 0.001 deg)
  // Which sensor axis each device field reports: "+X", "-X", "+Y", "-Y".
  std::string device_x = "+X";
  std::string device_y = "+Y";
  std::vector<ScriptedFault> faults;
  RandomFaults random_faults;
  double late_ms = 1500.0;              // delay of a late_reply fault
  double disconnect_ms = 1000.0;        // how long a sensor-level disconnect fault lasts
  std::optional<double> turnaround_ms;  // overrides the bus's turnaround
  // modbus-generic only: the register layout the simulated device serves.
  int generic_function = 3;
  int generic_start_register = 0;
  std::string generic_type = "int16";
  std::string generic_word_order = "ABCD";
  double generic_scale = 0.01;
  // jingyan-tll90s only: its tilt mode (0x0064: 0 single, 1 dual axis) and unit (0x0065:
  // 0 deg, 1 mm/m, 2 slope) registers (docs/devices.md). The X/Y registers carry 0.001 deg
  // counts whatever these say: plumbsim does not model the other modes, it lets a test
  // show that the driver refuses a device in them instead of reading it.
  int jingyan_mode = 1;
  int jingyan_unit = 0;
};

struct BusSpec {
  std::string name = "bus0";  // link name under --link-dir
  int baud = 9600;
  char parity = 'N';
  int data_bits = 8;
  int stop_bits = 1;
  bool byte_timing = false;    // delay replies by the line time of the configured framing
  double turnaround_ms = 0.0;  // fixed device turnaround
  std::vector<SensorSpec> sensors;
  std::vector<ScriptedFault> faults;  // bus-level (disconnect)
  // "modbus-rtu" / "bcd" (a pty) or "canopen" / "j1939" (a CAN segment on a unix socket,
  // sim_can_bus.hpp); empty: from the presets. Serial settings do not apply to CAN.
  std::string protocol;
};

struct CalibrationSpec;  // calibration_rig.hpp

struct TowerSpec {
  std::uint64_t seed = 1;
  std::vector<BusSpec> buses;
  // The scenario's `calibration` block (a rig tilting one sensor's platform), when present.
  std::shared_ptr<const CalibrationSpec> calibration;
};

// The platform state that replaces a sensor's tower tilt while it sits on the calibration
// rig: axis tilts of the platform (conventions §4) and, when set, the sensor temperature.
struct PlatformOverride {
  double x_deg = 0.0;
  double y_deg = 0.0;
  std::optional<double> temperature_c;
};

// The truth at one instant for one sensor.
struct Truth {
  double xt_deg = 0.0;  // true tower-frame axis tilts
  double yt_deg = 0.0;
  double sx_deg = 0.0;  // noise-free sensor-axis readings (after mounting)
  double sy_deg = 0.0;
  double device_x_deg = 0.0;  // noise-free device fields
  double device_y_deg = 0.0;
  double temperature_c = 0.0;
};

// Scenario maths at UTC time utc_ns, t_s seconds since the simulator started.
// With `platform`, its axis tilts replace X_T, Y_T (the platform takes the tower's place in
// the mounting) and its temperature, when set, the temperature scenario.
Truth truth_at(const SensorSpec& spec, std::int64_t utc_ns, double t_s,
               const PlatformOverride* platform = nullptr);

}  // namespace plumb::sim
