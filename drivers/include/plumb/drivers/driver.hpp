// SPDX-License-Identifier: Apache-2.0
// The driver seam: a bus owning one link (a serial port, or a CAN channel: can_bus.hpp),
// sensors on it, one transaction per poll.
//
// An RS-485 bus is half duplex, so a Bus object owns the port and serialises every
// transaction; several sensors (slave addresses) share it. A poller (issue 5) owns one Bus
// per port and calls poll() for one sensor at a time, each within a deadline. Nothing on the
// poll path throws: errors are DriverError values.
//
// Drivers are selected by name (the preset names of presets.hpp, e.g. "witmotion-wt901c-485")
// from plain option structs; an unknown name or option key is an invalid_config error whose
// message lists the valid ones. The per-sensor driver name decides the bus protocol family
// ("modbus-rtu" or "bcd" on a serial port, "canopen" or "j1939" on CAN: can_bus.hpp); all
// sensors of one Bus share a family.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "plumb/reading.hpp"
#include "plumb/result.hpp"
#include "plumb/time.hpp"

namespace plumb::drivers {

// Why a transaction (or opening a port) failed.
enum class DriverErrc : std::uint16_t {
  timeout = 1,       // no (complete) reply within the response/byte timeout or the deadline
  checksum,          // CRC (Modbus) or checksum (BCD) mismatch
  framing,           // wrong length, header, command echo, BCD digit > 9, truncated frame
  wrong_address,     // a reply from another slave address than the one asked
  modbus_exception,  // the slave answered with a Modbus exception (code in DriverError)
  out_of_range,      // decoded value outside the device's measuring range, or non-finite
  port_unavailable,  // the port cannot be opened (missing, unplugged, hung up)
  port_busy,         // another process holds the port (flock / TIOCEXCL)
  invalid_config,    // unknown driver name or option, bad option value
  io_error,          // any other system-call failure (errno in the message)
  // The device answers, but a mode or unit register says its axes are not what the driver
  // reads (JingYan 0x64/0x65, docs/devices.md): not transient, the sensor is faulted until
  // someone sets the device up again.
  device_setup,
};

constexpr const char* to_string(DriverErrc e) noexcept {
  switch (e) {
    case DriverErrc::timeout:
      return "timeout";
    case DriverErrc::checksum:
      return "checksum";
    case DriverErrc::framing:
      return "framing";
    case DriverErrc::wrong_address:
      return "wrong_address";
    case DriverErrc::modbus_exception:
      return "modbus_exception";
    case DriverErrc::out_of_range:
      return "out_of_range";
    case DriverErrc::port_unavailable:
      return "port_unavailable";
    case DriverErrc::port_busy:
      return "port_busy";
    case DriverErrc::invalid_config:
      return "invalid_config";
    case DriverErrc::io_error:
      return "io_error";
    case DriverErrc::device_setup:
      return "device_setup";
  }
  return "unknown";
}

struct DriverError {
  DriverErrc code = DriverErrc::io_error;
  std::string message;
  // Modbus exception code (Modbus Application Protocol v1.1b3 §7: 1 illegal function,
  // 2 illegal data address, 3 illegal data value, 4 server device failure, ...), when
  // code == modbus_exception; 0 otherwise.
  std::uint8_t modbus_exception = 0;
};

template <class T>
using DriverResult = Result<T, DriverError>;
using DriverStatus = Result<void, DriverError>;

inline Unexpected<DriverError> driver_fail(DriverErrc code, std::string message,
                                           std::uint8_t modbus_exception = 0) {
  return {DriverError{code, std::move(message), modbus_exception}};
}

// Serial line settings of one bus.
struct SerialSettings {
  std::string device;  // e.g. /dev/ttyUSB0, or a plumbsim link such as /run/plumbsim/bus0
  int baud = 9600;
  char parity = 'N';  // 'N', 'E' or 'O'
  int data_bits = 8;
  int stop_bits = 1;
};

// Bus-level options: the port and the timing every transaction on it obeys.
struct BusOptions {
  std::string protocol;  // serial: "modbus-rtu" or "bcd"; protocol_of(driver name) gives it
  SerialSettings serial;
  std::int64_t response_timeout_ms = 500;   // libmodbus 3.1.6 default (docs/devices.md §1)
  std::int64_t byte_timeout_ms = 500;       // libmodbus 3.1.6 default (docs/devices.md §1)
  std::int64_t inter_request_pause_ms = 0;  // silence kept after each transaction
  bool rs485_mode = true;  // ask the kernel for RS-485 mode; failure is only a warning
  bool lock = true;        // flock + TIOCEXCL the port (never turn off in production)
  // RS-485 driver-enable hook for transceivers without kernel RS-485 support (a GPIO DE/RE
  // line, docs/devices.md §6): called with true before a request is sent and with false once it
  // has left the UART. Modbus: through libmodbus's custom RTS (modbus_rtu_set_custom_rts,
  // docs/devices.md §1; libmodbus then also waits one character per byte sent). Must not block.
  // The one DE/RE mechanism of plumb: bind a GPIO line with direction_hook (gpio.hpp).
  std::function<void(bool transmit)> direction;
};

// One sensor on a bus: its id, driver (preset) name, address and preset overrides.
struct SensorOptions {
  std::string id;
  std::string driver;
  int address = -1;  // -1: the preset's default address
  // Overrides of the preset, key -> value as text (register map fields, BCD fields, range).
  // Keys per family: modbus_option_keys() / bcd_option_keys().
  std::map<std::string, std::string> options;
};

// A bus: one port, its sensors, one transaction at a time. Not thread-safe: one owner.
class Bus {
 public:
  virtual ~Bus() = default;
  Bus() = default;
  Bus(const Bus&) = delete;
  Bus& operator=(const Bus&) = delete;

  // "modbus-rtu", "bcd", "canopen" or "j1939".
  [[nodiscard]] virtual std::string_view protocol() const noexcept = 0;

  // Adds a sensor (configuration time). Returns its index for poll().
  virtual DriverResult<std::size_t> add_sensor(const SensorOptions& options) = 0;
  [[nodiscard]] virtual std::size_t sensor_count() const noexcept = 0;
  [[nodiscard]] virtual const SensorOptions& sensor(std::size_t index) const = 0;

  // Opens and locks the port. port_busy when another process holds it.
  virtual DriverStatus open() = 0;
  virtual void close() noexcept = 0;
  [[nodiscard]] virtual bool is_open() const noexcept = 0;

  // One read transaction with sensor `index`, finished (reply or error) before `deadline`
  // (CLOCK_MONOTONIC) as well as within the configured timeouts. A closed port is reopened
  // first; a hung-up port is closed and reported as port_unavailable.
  virtual DriverResult<RawReading> poll(std::size_t index, MonoTime deadline) = 0;
};

// Every driver (preset) name, sorted.
std::vector<std::string> driver_names();
// The protocol family of a driver name, or invalid_config listing the valid names.
DriverResult<std::string> protocol_of(std::string_view driver);
// Option keys a sensor of that family accepts (for messages and --help).
std::span<const std::string_view> modbus_option_keys();
std::span<const std::string_view> bcd_option_keys();

// Creates a (closed) bus. invalid_config for an unknown protocol or bad serial settings.
DriverResult<std::unique_ptr<Bus>> make_bus(const BusOptions& options);

}  // namespace plumb::drivers
