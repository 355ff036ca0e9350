// SPDX-License-Identifier: Apache-2.0
// OutputLine over libgpiod 1.6: chip lookup, output request, set, release (docs/devices.md §6).
#include "plumb/drivers/gpio_gpiod.hpp"

#include <fmt/format.h>
#include <gpiod.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

#include "gpiod_chip.hpp"

namespace plumb::drivers {

namespace {

using detail::Chip;

class GpiodLine final : public OutputLine {
 public:
  GpiodLine(Chip chip, gpiod_line* line, std::string name, bool level)
      : chip_(std::move(chip)), line_(line), name_(std::move(name)), level_(level) {}
  ~GpiodLine() override {
    if (line_ != nullptr) gpiod_line_release(line_);  // before the chip closes
  }

  std::string_view name() const noexcept override { return name_; }
  DriverStatus set(bool active) noexcept override {
    // The request carries the active-low flag: 1 is always "active".
    if (gpiod_line_set_value(line_, active ? 1 : 0) != 0)
      return driver_fail(DriverErrc::io_error,
                         fmt::format("{}: gpiod_line_set_value: {}", name_, std::strerror(errno)));
    level_ = active;
    return {};
  }
  bool get() const noexcept override { return level_; }

 private:
  Chip chip_;
  gpiod_line* line_;  // owned by the chip; released in the destructor
  std::string name_;
  bool level_;
};

}  // namespace

DriverResult<std::unique_ptr<OutputLine>> open_gpio_line(const GpioLineConfig& c) {
  const std::string name = c.name.empty() ? fmt::format("{}:{}", c.chip, c.offset) : c.name;
  auto found = detail::find_gpio_line(c.chip, c.offset, name);
  if (!found) return unexpected(found.error());
  auto [chip, line] = std::move(*found);
  const int flags = c.active_low ? GPIOD_LINE_REQUEST_FLAG_ACTIVE_LOW : 0;
  if (gpiod_line_request_output_flags(line, c.consumer.c_str(), flags, c.initial_active ? 1 : 0) !=
      0) {
    const int e = errno;
    return driver_fail(
        e == EBUSY ? DriverErrc::port_busy : DriverErrc::io_error,
        fmt::format("{}: requesting the line as output: {}", name, std::strerror(e)));
  }
  return std::unique_ptr<OutputLine>(
      std::make_unique<GpiodLine>(std::move(chip), line, name, c.initial_active));
}

bool gpio_chip_present() noexcept {
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator("/dev", ec))
    if (e.path().filename().string().rfind("gpiochip", 0) == 0) return true;
  return false;
}

}  // namespace plumb::drivers
