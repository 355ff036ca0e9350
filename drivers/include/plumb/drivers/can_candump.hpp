// SPDX-License-Identifier: Apache-2.0
// candump -l log lines: parse, format, load a capture file, and replay it into a CanChannel.
//
// Format (docs/devices.md §5, can-utils candump -l): `(1436509052.249713) can0
// 18FF0203#0102030405060708` — seconds.microseconds since the epoch, interface, identifier (3 hex
// digits standard, 8 extended), '#', 0-8 data bytes in hex; `ID#R` (optionally `R<dlc>`) is a
// remote frame. CAN FD lines (`##`) are not supported. Capture files may start with `# Key: value`
// header lines (docs/conventions.md "Replay tests from captures"); blank lines are ignored.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "plumb/drivers/can_frame.hpp"
#include "plumb/drivers/driver.hpp"

namespace plumb::drivers::candump {

struct LoggedFrame {
  std::int64_t utc_ns = 0;
  std::string interface;
  CanFrame frame;
};

DriverResult<LoggedFrame> parse_line(std::string_view line);
std::string format_line(const LoggedFrame& f);

struct Capture {
  std::vector<std::pair<std::string, std::string>> header;  // "# Key: value"
  std::vector<LoggedFrame> frames;
};
// Errors name the file and line.
DriverResult<Capture> load(const std::string& path);
DriverResult<Capture> parse(std::string_view text, const std::string& name = "<text>");

// Writes the frames into `out` in order. With pace = true it keeps the recorded spacing
// (relative to the first frame); otherwise as fast as the channel takes them.
DriverStatus replay(const std::vector<LoggedFrame>& frames, CanChannel& out, bool pace);

}  // namespace plumb::drivers::candump
