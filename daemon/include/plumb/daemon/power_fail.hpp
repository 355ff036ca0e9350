// SPDX-License-Identifier: Apache-2.0
// The power-fail input of plumbd (issue 12; docs/storage.md §3 "What a power cut can and
// cannot lose"): a GPIO line wired to a supply supervisor or a supercap controller, which
// signals that the supply is failing some time (the hold-up time) before it is gone.
//
// The watch owns the line's event fd (drivers/gpio_edge.hpp) and sits in the main loop's
// epoll set like any other source: no thread and no periodic wake-up of its own. On the
// asserting edge it calls its action (Runtime::power_fail): the writer commits and syncs
// everything buffered at once and every later sample as it arrives; the release, if the cut
// did not come, returns to the durability window. Both are logged and stored as events.
#pragma once

#include <functional>
#include <memory>
#include <string>

#include "plumb/config/config.hpp"
#include "plumb/drivers/gpio_edge.hpp"

namespace plumb::daemon {

class PowerFailWatch {
 public:
  // action(asserted, detail): the input changed state (detail: for the log and the event).
  using Action = std::function<void(bool asserted, const std::string& detail)>;
  PowerFailWatch(std::unique_ptr<drivers::EdgeInput> input, Action action);

  // For the event loop: readable when an edge is queued.
  [[nodiscard]] int fd() const noexcept { return input_->fd(); }
  // Acts on an input asserted already when it was requested (a start during a brown-out).
  void start();
  // Call when fd() is readable: reads the queued edges and acts on a change of state. false
  // when the input failed (a read error, logged): stop watching its fd.
  bool on_ready();
  [[nodiscard]] bool asserted() const noexcept { return asserted_; }
  [[nodiscard]] std::uint64_t edges() const noexcept { return edges_; }

 private:
  void act(bool asserted, const char* how);
  std::unique_ptr<drivers::EdgeInput> input_;
  Action action_;
  bool asserted_ = false;
  std::uint64_t edges_ = 0;
};

// The configured input ([storage] power_fail_chip / power_fail_line / power_fail_edge), or
// null when none is configured or it cannot be opened (logged as an error: the daemon runs,
// with the durability window as its only bound on what a cut loses).
std::unique_ptr<drivers::EdgeInput> open_power_fail_input(const config::Config& cfg);

}  // namespace plumb::daemon
