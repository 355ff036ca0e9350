// SPDX-License-Identifier: Apache-2.0
// Wall-clock step detection (clock_step.hpp).
#include "plumb/daemon/clock_step.hpp"

#include <fmt/format.h>
#include <sys/timerfd.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>

namespace plumb::daemon {
namespace {

// realtime - monotonic, read so that preemption between the reads cannot pass for a step:
// monotonic before and after, the midpoint, retried while the two are more than 1 ms apart.
std::int64_t realtime_minus_monotonic() noexcept {
  std::int64_t best = 0;
  std::int64_t best_width = -1;
  for (int i = 0; i < 4; ++i) {
    const std::int64_t m0 = monotonic_ns();
    const std::int64_t u = utc_ns();
    const std::int64_t m1 = monotonic_ns();
    const std::int64_t width = m1 - m0;
    if (best_width < 0 || width < best_width) {
      best_width = width;
      best = u - (m0 + width / 2);
    }
    if (width <= kNsPerMs) break;
  }
  return best;
}

}  // namespace

ClockStepWatch::ClockStepWatch(std::int64_t threshold_ns)
    : timer_(::timerfd_create(CLOCK_REALTIME, TFD_NONBLOCK | TFD_CLOEXEC)),
      threshold_ns_(threshold_ns),
      offset_ns_(realtime_minus_monotonic()) {
  arm();
}

void ClockStepWatch::arm() {
  if (!timer_.valid()) return;
  // An absolute expiry far ahead: it never fires by itself; TFD_TIMER_CANCEL_ON_SET makes a
  // read fail with ECANCELED once the clock is set (timerfd_create(2)).
  itimerspec its{};
  its.it_value.tv_sec = static_cast<time_t>(utc_ns() / kNsPerS) + 10LL * 365 * 86'400;
  if (::timerfd_settime(timer_.get(), TFD_TIMER_ABSTIME | TFD_TIMER_CANCEL_ON_SET, &its, nullptr) !=
      0) {
    timer_.reset();
  }
}

std::optional<ClockStep> ClockStepWatch::check() {
  bool notified = false;
  if (timer_.valid()) {
    std::uint64_t expirations = 0;
    const ssize_t r = ::read(timer_.get(), &expirations, sizeof expirations);
    if (r < 0 && errno == ECANCELED) notified = true;
    if (notified || r == static_cast<ssize_t>(sizeof expirations)) arm();
  }
  const std::int64_t offset = realtime_minus_monotonic();
  const std::int64_t step = offset - offset_ns_;
  offset_ns_ = offset;
  if (std::llabs(step) <= threshold_ns_) return std::nullopt;
  ClockStep s;
  s.step_ns = step;
  s.after = now();
  s.kernel_notified = notified;
  return s;
}

std::string describe(const ClockStep& s) {
  return fmt::format("wall clock stepped {} by {:.3f} s (step_ns {}{})",
                     s.step_ns < 0 ? "back" : "forward",
                     static_cast<double>(std::llabs(s.step_ns)) / static_cast<double>(kNsPerS),
                     s.step_ns, s.kernel_notified ? ", clock set" : "");
}

storage::Event clock_step_event(const ClockStep& s) {
  storage::Event e;
  e.time = s.after;
  e.kind = storage::EventKind::clock_step;
  e.detail = describe(s);
  return e;
}

}  // namespace plumb::daemon
