// SPDX-License-Identifier: Apache-2.0
// EdgeInput over libgpiod 1.6: both-edge event request, the event fd, its records.
#include <fcntl.h>
#include <fmt/format.h>
#include <gpiod.h>
#include <linux/gpio.h>
#include <unistd.h>

#include <cerrno>
#include <cstddef>
#include <cstring>

#include "gpiod_chip.hpp"
#include "plumb/drivers/gpio_edge.hpp"

namespace plumb::drivers {

namespace {

// Reads every queued record of an event fd: the kernel's fixed-layout `gpioevent_data`
// (linux/gpio.h), read directly rather than through gpiod_line_event_read_fd_multiple.
// libgpiod's `gpiod_line_event` holds a `struct timespec`, whose size depends on the
// caller's time_t: Debian 12's armhf libgpiod2 is built with 32-bit time_t (12-byte
// events) and plumb's armhf build with _TIME_BITS=64 (24-byte events), so through libgpiod
// every event type after the first bytes was read from the wrong offset (docs/cross.md §3).
DriverResult<int> read_event_fd(int fd, AssertEdge edge, std::string_view name, bool& asserted) {
  constexpr std::size_t kBatch = 16;
  int total = 0;
  for (;;) {
    gpioevent_data events[kBatch];
    const ssize_t got = read(fd, events, sizeof events);
    if (got < 0) {
      if (errno == EAGAIN || errno == EWOULDBLOCK) break;  // drained
      if (errno == EINTR) continue;
      return driver_fail(DriverErrc::io_error,
                         fmt::format("{}: reading GPIO events: {}", name, std::strerror(errno)));
    }
    // End of file: the line's request is gone (libgpiod 1.6 reports it as EIO too).
    if (got == 0) {
      return driver_fail(DriverErrc::io_error,
                         fmt::format("{}: GPIO event fd reached end of file", name));
    }
    // The kernel queues whole records: a partial one is not an event fd's.
    if (static_cast<std::size_t>(got) % sizeof(gpioevent_data) != 0) {
      return driver_fail(DriverErrc::io_error,
                         fmt::format("{}: GPIO event read of {} bytes is not a whole number of "
                                     "{}-byte records",
                                     name, got, sizeof(gpioevent_data)));
    }
    const std::size_t n = static_cast<std::size_t>(got) / sizeof(gpioevent_data);
    for (std::size_t i = 0; i < n; ++i) {
      const bool rising = events[i].id == GPIOEVENT_EVENT_RISING_EDGE;
      asserted = rising == (edge == AssertEdge::rising);
    }
    total += static_cast<int>(n);
    if (n < kBatch) break;  // a short read: nothing more queued
  }
  return total;
}

// What both edge inputs share: the event fd, made non-blocking (a spurious wake-up of the
// event loop reads nothing), its records, the name and the state at the start. Who owns the
// fd is the subclass's.
class EventFdEdgeInput : public EdgeInput {
 public:
  std::string_view name() const noexcept override { return name_; }
  int fd() const noexcept override { return fd_; }
  DriverResult<int> read_edges(bool& asserted) noexcept override {
    return read_event_fd(fd_, edge_, name_, asserted);
  }
  bool initially_asserted() const noexcept override { return initially_; }

 protected:
  EventFdEdgeInput(int fd, AssertEdge edge, std::string name, bool initially)
      : fd_(fd), edge_(edge), name_(std::move(name)), initially_(initially) {
    const int fl = fcntl(fd_, F_GETFL);
    if (fl >= 0) (void)fcntl(fd_, F_SETFL, fl | O_NONBLOCK);
  }

 private:
  int fd_;
  AssertEdge edge_;
  std::string name_;
  bool initially_;
};

// An event fd handed over by the caller: owned, closed on destruction.
class FdEdgeInput final : public EventFdEdgeInput {
 public:
  FdEdgeInput(int fd, AssertEdge edge, std::string name, bool initially)
      : EventFdEdgeInput(fd, edge, std::move(name), initially) {}
  ~FdEdgeInput() override {
    if (fd() >= 0) close(fd());
  }
  FdEdgeInput(const FdEdgeInput&) = delete;
  FdEdgeInput& operator=(const FdEdgeInput&) = delete;
};

using detail::Chip;

// A libgpiod line's event request: its fd is owned by the request.
class GpiodEdgeInput final : public EventFdEdgeInput {
 public:
  GpiodEdgeInput(Chip chip, gpiod_line* line, AssertEdge edge, std::string name, bool initially)
      : EventFdEdgeInput(gpiod_line_event_get_fd(line), edge, std::move(name), initially),
        chip_(std::move(chip)),
        line_(line) {}
  ~GpiodEdgeInput() override {
    if (line_ != nullptr) gpiod_line_release(line_);  // closes the event fd; before the chip
  }
  GpiodEdgeInput(const GpiodEdgeInput&) = delete;
  GpiodEdgeInput& operator=(const GpiodEdgeInput&) = delete;

 private:
  Chip chip_;
  gpiod_line* line_;  // owned by the chip; released in the destructor
};

}  // namespace

DriverResult<std::unique_ptr<EdgeInput>> open_gpio_edge_input(const GpioEdgeConfig& c) {
  const std::string name = c.name.empty() ? fmt::format("{}:{}", c.chip, c.offset) : c.name;
  auto found = detail::find_gpio_line(c.chip, c.offset, name);
  if (!found) return unexpected(found.error());
  auto [chip, line] = std::move(*found);
  // Both edges, no active-low flag: the event types are electrical, mapped by c.edge.
  if (gpiod_line_request_both_edges_events(line, c.consumer.c_str()) != 0) {
    const int e = errno;
    return driver_fail(e == EBUSY ? DriverErrc::port_busy : DriverErrc::io_error,
                       fmt::format("{}: requesting edge events: {}", name, std::strerror(e)));
  }
  const int level = gpiod_line_get_value(line);  // electrical: 1 high, 0 low, -1 error
  if (level < 0) {
    const int e = errno;
    gpiod_line_release(line);
    return driver_fail(DriverErrc::io_error,
                       fmt::format("{}: reading the line: {}", name, std::strerror(e)));
  }
  const bool initially = (level == 1) == (c.edge == AssertEdge::rising);
  return std::unique_ptr<EdgeInput>(
      std::make_unique<GpiodEdgeInput>(std::move(chip), line, c.edge, name, initially));
}

std::unique_ptr<EdgeInput> edge_input_from_fd(int fd, AssertEdge edge, std::string name,
                                              bool initially_asserted) {
  return std::make_unique<FdEdgeInput>(fd, edge, std::move(name), initially_asserted);
}

}  // namespace plumb::drivers
