// SPDX-License-Identifier: Apache-2.0
// The power-fail input: edges of a GPIO line -> the writer commits at once (power_fail.hpp).
#include "plumb/daemon/power_fail.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

namespace plumb::daemon {

PowerFailWatch::PowerFailWatch(std::unique_ptr<drivers::EdgeInput> input, Action action)
    : input_(std::move(input)), action_(std::move(action)) {}

void PowerFailWatch::start() {
  if (input_->initially_asserted() && !asserted_) act(true, "asserted at start");
}

bool PowerFailWatch::on_ready() {
  bool now = asserted_;
  auto n = input_->read_edges(now);
  if (!n) {
    spdlog::error(
        "power-fail input {}: {}; no longer watched (the durability window bounds "
        "what a power cut loses)",
        input_->name(), n.error().message);
    return false;
  }
  edges_ += static_cast<std::uint64_t>(*n);
  // Edges that cancel out (a glitch shorter than one wake-up) leave the state as it was.
  if (now != asserted_) act(now, now ? "asserted" : "released");
  return true;
}

void PowerFailWatch::act(bool asserted, const char* how) {
  asserted_ = asserted;
  const std::string detail =
      asserted ? fmt::format(
                     "power-fail input {} {}: committing and syncing everything "
                     "buffered now, and every sample as it arrives",
                     input_->name(), how)
               : fmt::format(
                     "power-fail input {} {}: the supply held; samples commit once "
                     "per durability window again",
                     input_->name(), how);
  if (asserted)
    spdlog::warn("{}", detail);
  else
    spdlog::info("{}", detail);
  action_(asserted, detail);
}

std::unique_ptr<drivers::EdgeInput> open_power_fail_input(const config::Config& cfg) {
  const auto& s = cfg.storage;
  if (s.power_fail_chip.empty()) return nullptr;
  drivers::GpioEdgeConfig g;
  g.chip = s.power_fail_chip;
  g.offset = s.power_fail_line;
  g.edge = s.power_fail_rising ? drivers::AssertEdge::rising : drivers::AssertEdge::falling;
  auto in = drivers::open_gpio_edge_input(g);
  if (!in) {
    spdlog::error("{}:{}: storage.power_fail_chip: {}; running without the power-fail input",
                  cfg.source, s.power_fail_key_line, in.error().message);
    return nullptr;
  }
  spdlog::info("power-fail input {} ({} edge asserts){}", (*in)->name(),
               s.power_fail_rising ? "rising" : "falling",
               (*in)->initially_asserted() ? ": ASSERTED NOW" : "");
  return std::move(*in);
}

}  // namespace plumb::daemon
