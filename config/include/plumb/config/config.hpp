// SPDX-License-Identifier: Apache-2.0
// plumbd's configuration: the tower, its levels, buses and sensors, storage, socket, logging.
//
// Loaded from one TOML file (config/plumbd.example.toml is the annotated example and the
// embedded default). Loading validates everything: every error names the file, line, key
// and what was expected; unknown keys are errors; cross-checks between sections too.
// Frames and signs follow docs/conventions.md (§4 axis mapping, §5 tower frame).
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "plumb/alarms/spec.hpp"
#include "plumb/config/uplink.hpp"
#include "plumb/drivers/can_bus.hpp"
#include "plumb/drivers/driver.hpp"
#include "plumb/result.hpp"

namespace plumb::config {

// Where a sensor's X or Y (docs/conventions.md §4) comes from: a device axis and a sign.
struct AxisSource {
  bool from_device_y = false;  // false: device x, true: device y
  bool negate = false;
};

enum class SensorType { asin, atan };  // conventions.md §4

// The tower's axis between its base and the lowest level (conventions.md §5, "Base segment").
enum class TowerBase {
  fixed,     // "fixed": zero slope at height 0 (default)
  rotating,  // "rotating": the foundation rotates, L1's slope held down to the base
};

struct Tower {
  std::string id;
  double x_azimuth_deg = 0.0;  // A_T: azimuth of x_T, clockwise from north (§5)
  double height_m = 0.0;       // H: height of the top above the base
  TowerBase base = TowerBase::fixed;
};

struct Level {
  std::string name;
  double height_m = 0.0;                              // above the tower base
  int line = 0;                                       // line of its [[level]] header, for messages
  std::string key;                                    // "level[0]", for messages
  std::map<std::string, int, std::less<>> key_lines;  // line of each key, for messages
};

struct GpioLines {
  std::string chip;                    // e.g. "gpiochip0"; empty: no GPIO on this bus
  std::optional<unsigned> de_re_line;  // RS-485 direction line (offset on the chip)
  std::optional<unsigned> power_line;  // load switch of the bus's sensors
  bool power_active_low = false;
  // Power cycling through power_line (poller::PowerSwitchPlan): after this many consecutive
  // failures of a sensor the switch goes off for power_off_ms, on, and the sensor is polled
  // again after power_settle_ms; two cycles are at least power_min_interval_ms apart.
  int power_cycle_after = 5;
  std::int64_t power_off_ms = 2000;
  std::int64_t power_settle_ms = 3000;
  std::int64_t power_min_interval_ms = 600'000;
};

struct Bus {
  std::string name;
  std::string protocol;         // "modbus-rtu", "bcd" (serial); "canopen", "j1939" (CAN)
  drivers::BusOptions options;  // serial settings and timeouts (serial protocols)
  // CAN protocols: interface ("can0", or "unix:PATH" for a simulated segment) and the
  // CANopen set-up; a poll waits at most options.response_timeout_ms for its frame.
  drivers::CanBusOptions can;
  GpioLines gpio;
  std::int64_t turnaround_ms = 20;  // assumed device turnaround for the bus-capacity check
  int line = 0;                     // line of the [[bus]] header, for messages
  std::string key;                  // "bus[0]", for messages
  std::map<std::string, int, std::less<>> key_lines;  // line of each key, for messages
};

// A surveyed bracket-to-tower offset of a sensor's platform (docs/conventions.md §6; the
// model's BracketOffset, model/apply.hpp step 4): axis tilts in the platform axes N_PT/E_PT
// in axis-tilt form, ADDED like calibration corrections, i.e. the negated tilt the platform
// shows while the tower axis is truly vertical, plus a correction to the nominal yaw.
struct BracketOffset {
  double x_deg = 0.0;               // b_x, along N_PT (the sensor's x after calibration)
  double y_deg = 0.0;               // b_y, along E_PT
  double yaw_correction_deg = 0.0;  // added to yaw_deg for the platform-to-tower rotation
};

// Temperature coefficients of a sensor's zero offsets (docs/conventions.md §6,
// "Temperature"): X' = X - coeff_x (T - ref), Y' = Y - coeff_y (T - ref) on the mapped sensor
// axes, applied before the calibration.
struct TemperatureCoefficients {
  double coeff_x_deg_per_c = 0.0;
  double coeff_y_deg_per_c = 0.0;
  double ref_c = 20.0;
};

struct Sensor {
  std::string id;
  std::string bus;
  std::string level;
  drivers::SensorOptions driver;  // id, driver (preset) name, address, overrides
  AxisSource x{false, false};
  AxisSource y{true, false};
  SensorType type = SensorType::asin;
  double nominal_yaw_deg = 0.0;  // psi of x_S from x_T, clockwise from above (§5)
  std::int64_t poll_interval_ms = 1000;
  double range_deg = 90.0;               // |angle| beyond this is flagged out of range
  double max_step_deg = 5.0;             // a step larger than this between polls is a jump
  std::optional<BracketOffset> bracket;  // absent: outputs say "bracket_offset: unknown"
  std::optional<TemperatureCoefficients> temperature;  // absent: no temperature compensation
  // Noise class of this sensor for field calibration (1-sigma of one reading, deg;
  // docs/calibration.md "Configuration"); absent: [calibration] sensor_noise_deg.
  std::optional<double> calibration_noise_deg;
  int line = 0;                                       // line of its [[sensor]] header, for messages
  std::string key;                                    // "sensor[0]", for messages
  std::map<std::string, int, std::less<>> key_lines;  // line of each key, for messages
  int resolved_address = -1;  // the address actually used (preset default applied)
};

struct Storage {
  std::string path = "/var/lib/plumb/plumb.db";
  std::int64_t raw_retention_days = 400;
  std::int64_t max_size_mb = 4096;
  // How much a sudden power cut may lose (docs/storage.md §3): samples commit at this
  // window; events, calibration commands, reload and stop commit at once.
  std::int64_t durability_window_s = 30;
  std::int64_t batch_max_samples = 20'000;  // bound on one transaction (memory), not the policy
  std::int64_t batch_max_ms = 0;            // 0 = the durability window; else overrides it (ms)
  double card_endurance_tbw = 0;  // the card's rated endurance (TB written); 0 = not given
  // Power-fail input (docs/storage.md §3 "What a power cut can and cannot lose"): a GPIO line
  // wired to a supply supervisor or supercap controller. On its asserting edge everything
  // buffered is committed and synced at once, and until it is released every sample is.
  std::string power_fail_chip;     // empty: no power-fail input
  unsigned power_fail_line = 0;    // line offset on the chip
  bool power_fail_rising = false;  // power_fail_edge: "falling" (default) or "rising"
  int power_fail_key_line = 0;     // line of power_fail_chip in the file, for messages
};

struct Socket {
  std::string path = "/run/plumb/plumbd.sock";
  std::string read_group = "plumb";
  std::string admin_group = "plumb-admin";
  unsigned mode = 0660;
  std::int64_t max_clients = 64;
  // Of max_clients, kept for root and admin_group (docs/protocol.md, Transport).
  std::int64_t reserved_admin_clients = 8;
  std::int64_t max_clients_per_uid = 16;  // root is not limited by it
  std::int64_t idle_timeout_s = 600;      // a silent non-watch connection is closed; 0: never
};

// [calibration]: the field session computation's defaults (docs/calibration.md
// "Configuration"; model::FieldSessionOptions).
struct Calibration {
  double settled_window_s = 60.0;  // settled window before each mark (s)
  double sensor_noise_deg = 0.01;  // noise class: movement rule (5x) and moved/spread gates
  double max_sigma_deg = 0.01;     // gate: predicted geodetic pitch/roll 1-sigma above this
};

struct Logging {
  std::string level = "info";           // trace, debug, info, warning, error
  std::int64_t repeat_suppress_s = 60;  // identical messages logged at most once per window
};

// The line of `key` in an item's table, or of its header when the key is absent.
template <class Item>
int line_of_key(const Item& item, std::string_view key) {
  const auto it = item.key_lines.find(key);
  return it == item.key_lines.end() ? item.line : it->second;
}

struct Config {
  std::string source;  // file name, or "<embedded default>"
  Tower tower;
  std::vector<Level> levels;
  std::vector<Bus> buses;
  std::vector<Sensor> sensors;
  Storage storage;
  Socket socket;
  Logging logging;
  Calibration calibration;
  Uplink uplink;                          // [uplink]: disabled when absent (docs/uplink.md)
  std::vector<alarms::AlarmSpec> alarms;  // [[alarm]] (docs/alarms.md; config/src/alarm_config.cpp)
  alarms::HookSettings alarm_hook;        // [alarms]: on_alarm, its timeout and queue

  [[nodiscard]] const Bus* find_bus(std::string_view name) const;
  [[nodiscard]] const Level* find_level(std::string_view name) const;
};

// One problem of a configuration file: where, which key, what.
struct ConfigProblem {
  std::string file;
  int line = 0;
  std::string key;      // "bus[0].baud"; empty for a problem of the file (TOML syntax)
  std::string message;  // "expected an integer in [1200, 4000000], got a string"
  // "FILE:LINE: key 'K': message" (no key: "FILE:LINE: message").
  [[nodiscard]] std::string text() const;
};

// All problems found (every one, in file order of discovery, each once), as lines
// "FILE:LINE: key 'K': message" and as fields.
struct ConfigError {
  std::vector<std::string> problems;
  std::vector<ConfigProblem> items;  // the same problems, field by field
  [[nodiscard]] std::string message() const;
};

// Parses and validates TOML text. `name` appears in messages. ${VAR} and ${VAR:-default}
// in string values expand from the environment (an undefined ${VAR} is an error).
Result<Config, ConfigError> parse(std::string_view toml_text, std::string_view name);
Result<Config, ConfigError> load_file(const std::string& path);

// Warnings about a valid configuration that only the machine can answer: each serial bus
// whose device does not exist now ("FILE:LINE: key 'bus[0].device': warning: ..."). Not
// errors: a USB adapter may be plugged in later, and plumbd retries its port.
std::vector<std::string> device_warnings(const Config& cfg);

// The annotated example shipped in config/plumbd.example.toml, compiled in.
std::string_view embedded_default();

// True for the CAN protocols ("canopen", "j1939"), whose buses have no serial settings.
bool is_can_protocol(std::string_view protocol) noexcept;

// Estimated duration of one poll transaction on a serial bus (request, reply, two
// 3.5-character silences, the device turnaround): drivers/frame_timing.hpp, Modbus over
// Serial Line v1.02 §2.5. The same for every sensor of the bus.
double estimated_transaction_ms(const Bus& bus);

}  // namespace plumb::config
