// SPDX-License-Identifier: Apache-2.0
// The GPIO output-line seam (RS-485 DE/RE direction, sensor power switches) and its test fake.
//
// One DE/RE mechanism: BusOptions::direction (driver.hpp), here bound to a line by
// direction_hook().
//
// docs/devices.md §6: libgpiod 1.6 drives the real lines (gpio_gpiod.hpp); there is no gpio-sim
// or gpio-mockup here, so everything above this interface is tested with FakeOutputLine,
// which records every change with its CLOCK_MONOTONIC time.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

#include "plumb/drivers/driver.hpp"

namespace plumb::drivers {

// One output line. `active` is the logical level (on, transmit); the implementation maps it
// to the electrical level (active-low lines are configured, never inverted by callers).
class OutputLine {
 public:
  virtual ~OutputLine() = default;
  OutputLine() = default;
  OutputLine(const OutputLine&) = delete;
  OutputLine& operator=(const OutputLine&) = delete;

  [[nodiscard]] virtual std::string_view name() const noexcept = 0;
  virtual DriverStatus set(bool active) noexcept = 0;
  [[nodiscard]] virtual bool get() const noexcept = 0;  // last level set
};

// The RS-485 DE/RE hook for BusOptions::direction driving `line` (borrowed: it must outlive
// the bus): active (transmit) while a request is sent, inactive (receive) otherwise. The
// Modbus bus installs it as libmodbus's custom RTS (docs/devices.md §1, §6), the BCD bus calls it
// around each write. A failing set() cannot be returned through the hook: the first failure
// is logged with the line's name and every failure counted in `failures` (may be null).
std::function<void(bool transmit)> direction_hook(OutputLine& line,
                                                  std::shared_ptr<std::atomic<long>> failures = {});

// A line change as the fake saw it.
struct LineChange {
  std::int64_t mono_ns = 0;
  bool active = false;
};

// Test fake: records every set() with its time; can be told to fail.
class FakeOutputLine final : public OutputLine {
 public:
  explicit FakeOutputLine(std::string name, bool initial = false)
      : name_(std::move(name)), level_(initial) {}

  [[nodiscard]] std::string_view name() const noexcept override { return name_; }
  DriverStatus set(bool active) noexcept override;
  [[nodiscard]] bool get() const noexcept override;

  [[nodiscard]] std::vector<LineChange> changes() const;
  void fail_next(int count);  // the next `count` set() calls fail with io_error

 private:
  std::string name_;
  mutable std::mutex mu_;  // the poller thread sets, the test thread reads
  bool level_;
  int fail_left_ = 0;
  std::vector<LineChange> changes_;
};

}  // namespace plumb::drivers
