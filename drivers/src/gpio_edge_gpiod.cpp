// SPDX-License-Identifier: Apache-2.0
// EdgeInput over libgpiod 1.6: both-edge event request, the event fd, its records.
#include <fcntl.h>
#include <fmt/format.h>
#include <gpiod.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "gpiod_chip.hpp"
#include "plumb/drivers/gpio_edge.hpp"

namespace plumb::drivers {

namespace {

// Reads every queued record of an event fd (gpiod_line_event_read_fd_multiple parses the
// kernel's gpioevent_data; at most 16 per call in libgpiod 1.6).
DriverResult<int> read_event_fd(int fd, AssertEdge edge, std::string_view name, bool& asserted) {
  int total = 0;
  for (;;) {
    gpiod_line_event events[16];
    const int n = gpiod_line_event_read_fd_multiple(fd, events, 16);
    if (n < 0) {
      if (errno == EAGAIN || errno == EWOULDBLOCK) break;  // drained
      if (errno == EINTR) continue;
      return driver_fail(DriverErrc::io_error,
                         fmt::format("{}: reading GPIO events: {}", name, std::strerror(errno)));
    }
    if (n == 0) break;
    for (int i = 0; i < n; ++i) {
      const bool rising = events[i].event_type == GPIOD_LINE_EVENT_RISING_EDGE;
      asserted = rising == (edge == AssertEdge::rising);
    }
    total += n;
    if (n < 16) break;  // a short read: nothing more queued
  }
  return total;
}

class FdEdgeInput final : public EdgeInput {
 public:
  FdEdgeInput(int fd, AssertEdge edge, std::string name, bool initially)
      : fd_(fd), edge_(edge), name_(std::move(name)), initially_(initially) {
    // Never block the event loop: a spurious wake-up reads nothing.
    const int fl = fcntl(fd_, F_GETFL);
    if (fl >= 0) (void)fcntl(fd_, F_SETFL, fl | O_NONBLOCK);
  }
  ~FdEdgeInput() override {
    if (fd_ >= 0) close(fd_);
  }
  std::string_view name() const noexcept override { return name_; }
  int fd() const noexcept override { return fd_; }
  DriverResult<int> read_edges(bool& asserted) noexcept override {
    return read_event_fd(fd_, edge_, name_, asserted);
  }
  bool initially_asserted() const noexcept override { return initially_; }

 private:
  int fd_;
  AssertEdge edge_;
  std::string name_;
  bool initially_;
};

using detail::Chip;

class GpiodEdgeInput final : public EdgeInput {
 public:
  GpiodEdgeInput(Chip chip, gpiod_line* line, AssertEdge edge, std::string name, bool initially)
      : chip_(std::move(chip)),
        line_(line),
        edge_(edge),
        name_(std::move(name)),
        initially_(initially),
        fd_(gpiod_line_event_get_fd(line)) {
    const int fl = fcntl(fd_, F_GETFL);
    if (fl >= 0) (void)fcntl(fd_, F_SETFL, fl | O_NONBLOCK);
  }
  ~GpiodEdgeInput() override {
    if (line_ != nullptr) gpiod_line_release(line_);  // closes the event fd; before the chip
  }
  std::string_view name() const noexcept override { return name_; }
  int fd() const noexcept override { return fd_; }
  DriverResult<int> read_edges(bool& asserted) noexcept override {
    return read_event_fd(fd_, edge_, name_, asserted);
  }
  bool initially_asserted() const noexcept override { return initially_; }

 private:
  Chip chip_;
  gpiod_line* line_;  // owned by the chip; released in the destructor
  AssertEdge edge_;
  std::string name_;
  bool initially_;
  int fd_;  // owned by the line request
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
