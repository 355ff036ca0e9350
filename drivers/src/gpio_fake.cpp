// SPDX-License-Identifier: Apache-2.0
// FakeOutputLine: the recording GPIO line the poller and DE/RE tests run against.
#include <fmt/format.h>

#include "plumb/drivers/gpio.hpp"
#include "plumb/time.hpp"

namespace plumb::drivers {

DriverStatus FakeOutputLine::set(bool active) noexcept {
  std::lock_guard lock(mu_);
  if (fail_left_ > 0) {
    --fail_left_;
    return driver_fail(DriverErrc::io_error, fmt::format("{}: injected set() failure", name_));
  }
  level_ = active;
  changes_.push_back({monotonic_ns(), active});
  return {};
}

bool FakeOutputLine::get() const noexcept {
  std::lock_guard lock(mu_);
  return level_;
}

std::vector<LineChange> FakeOutputLine::changes() const {
  std::lock_guard lock(mu_);
  return changes_;
}

void FakeOutputLine::fail_next(int count) {
  std::lock_guard lock(mu_);
  fail_left_ = count;
}

}  // namespace plumb::drivers
