// SPDX-License-Identifier: Apache-2.0
// A GPIO input watched for edges (the power-fail input of docs/storage.md §3), over
// libgpiod 1.6 (docs/devices.md §6; the 2.x API differs).
//
// The seam is the line's event file descriptor: libgpiod hands out the kernel's GPIO event
// fd (gpiod_line_event_get_fd), which becomes readable when an edge was queued and yields
// the kernel's `struct gpioevent_data` records (linux/gpio.h: u64 timestamp, u32 id; id 1 =
// rising, 2 = falling), read directly with read(2) (not gpiod_line_event_read_fd_multiple:
// its timespec depends on time_t, docs/cross.md §3). edge_input_from_fd()
// reads any such fd the same way, so a test writes those records into a pipe and exercises
// the code the real line runs (there is no gpio-sim here).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "plumb/drivers/driver.hpp"

namespace plumb::drivers {

// The electrical edge that means "asserted" (a supervisor's power-fail output, PFO, is
// usually active-low and open-drain: falling).
enum class AssertEdge : std::uint8_t { falling, rising };

class EdgeInput {
 public:
  virtual ~EdgeInput() = default;
  EdgeInput() = default;
  EdgeInput(const EdgeInput&) = delete;
  EdgeInput& operator=(const EdgeInput&) = delete;

  [[nodiscard]] virtual std::string_view name() const noexcept = 0;
  // Readable (poll/epoll) when at least one edge is queued.
  [[nodiscard]] virtual int fd() const noexcept = 0;
  // Consumes the queued edges (never blocks: call when fd() is readable). The number of
  // edges read; `asserted` is the state after the last of them (unchanged when none).
  virtual DriverResult<int> read_edges(bool& asserted) noexcept = 0;
  // The state when the line was requested (an input already asserted at start).
  [[nodiscard]] virtual bool initially_asserted() const noexcept = 0;
};

struct GpioEdgeConfig {
  std::string chip;  // name, /dev path, label or number (gpiod_chip_open_lookup)
  unsigned offset = 0;
  AssertEdge edge = AssertEdge::falling;
  std::string consumer = "plumb-power-fail";
  std::string name;  // for logs and events; defaults to chip:offset
};

// Requests the line for both edges (the asserting one, and the other: power restored),
// non-blocking. port_unavailable when the chip or line does not exist, port_busy when
// another consumer holds it.
DriverResult<std::unique_ptr<EdgeInput>> open_gpio_edge_input(const GpioEdgeConfig& config);

// The fd seam: an EdgeInput over `fd` (owned, closed with it) carrying gpioevent_data
// records, read exactly as the real line's event fd is.
std::unique_ptr<EdgeInput> edge_input_from_fd(int fd, AssertEdge edge, std::string name,
                                              bool initially_asserted = false);

}  // namespace plumb::drivers
