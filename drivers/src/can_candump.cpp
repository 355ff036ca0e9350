// SPDX-License-Identifier: Apache-2.0
// candump -l log parsing, formatting and replay through a CanChannel (docs/devices.md §5).
#include "plumb/drivers/can_candump.hpp"

#include <fmt/format.h>

#include <charconv>
#include <fstream>
#include <sstream>

#include "bus_common.hpp"
#include "plumb/time.hpp"

namespace plumb::drivers::candump {

namespace {

int hex_digit(char c) noexcept {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

Unexpected<DriverError> bad(std::string_view why, std::string_view line) {
  return driver_fail(DriverErrc::framing,
                     fmt::format("candump line: {}: '{}'", why, line.substr(0, 80)));
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() &&
         (s.back() == ' ' || s.back() == '\t' || s.back() == '\r' || s.back() == '\n'))
    s.remove_suffix(1);
  return s;
}

}  // namespace

DriverResult<LoggedFrame> parse_line(std::string_view line) {
  const std::string_view all = line;
  line = trim(line);
  if (line.size() < 2 || line.front() != '(') return bad("no '(' time stamp", all);
  const auto close = line.find(')');
  if (close == std::string_view::npos) return bad("no ')'", all);
  const std::string_view ts = line.substr(1, close - 1);
  const auto dot = ts.find('.');
  if (dot == std::string_view::npos || dot == 0 || ts.size() - dot - 1 != 6)
    return bad("time stamp is not seconds.microseconds", all);
  std::int64_t sec = 0, usec = 0;
  const auto r1 = std::from_chars(ts.data(), ts.data() + dot, sec);
  const auto r2 = std::from_chars(ts.data() + dot + 1, ts.data() + ts.size(), usec);
  if (r1.ec != std::errc{} || r1.ptr != ts.data() + dot || r2.ec != std::errc{} ||
      r2.ptr != ts.data() + ts.size() || sec < 0 || sec > 9'000'000'000 || usec < 0)
    return bad("bad time stamp", all);
  LoggedFrame out;
  out.utc_ns = sec * kNsPerS + usec * 1000;

  std::string_view rest = trim(line.substr(close + 1));
  const auto space = rest.find_first_of(" \t");
  if (space == std::string_view::npos || space == 0) return bad("no interface", all);
  out.interface = std::string(rest.substr(0, space));
  const std::string_view body = trim(rest.substr(space));
  if (body.find_first_of(" \t") != std::string_view::npos) return bad("trailing text", all);
  const auto hash = body.find('#');
  if (hash == std::string_view::npos) return bad("no '#'", all);
  const std::string_view id = body.substr(0, hash);
  std::string_view data = body.substr(hash + 1);
  if (!data.empty() && data.front() == '#')
    return driver_fail(DriverErrc::framing, "candump line: CAN FD (##) is not supported");
  if (id.size() != 3 && id.size() != 8) return bad("identifier is not 3 or 8 hex digits", all);
  std::uint32_t v = 0;
  for (char c : id) {
    const int d = hex_digit(c);
    if (d < 0) return bad("identifier is not hex", all);
    v = (v << 4) | static_cast<std::uint32_t>(d);
  }
  CanFrame& f = out.frame;
  f.extended = id.size() == 8;
  if (v > (f.extended ? kCanExtIdMask : kCanStdIdMask)) return bad("identifier out of range", all);
  f.id = v;
  if (!data.empty() && (data.front() == 'R' || data.front() == 'r')) {
    f.rtr = true;
    if (data.size() == 2 && data[1] >= '0' && data[1] <= '8')
      f.len = static_cast<std::uint8_t>(data[1] - '0');
    else if (data.size() != 1)
      return bad("bad remote frame length", all);
    return out;
  }
  if (data.size() % 2 != 0 || data.size() > 2 * kCanMaxData)
    return bad("data is not 0-8 hex bytes", all);
  for (std::size_t k = 0; k < data.size(); k += 2) {
    const int hi = hex_digit(data[k]), lo = hex_digit(data[k + 1]);
    if (hi < 0 || lo < 0) return bad("data is not hex", all);
    f.data[k / 2] = static_cast<std::uint8_t>(hi * 16 + lo);
  }
  f.len = static_cast<std::uint8_t>(data.size() / 2);
  return out;
}

std::string format_line(const LoggedFrame& lf) {
  const auto& f = lf.frame;
  std::string s = fmt::format("({}.{:06d}) {} ", lf.utc_ns / kNsPerS, (lf.utc_ns % kNsPerS) / 1000,
                              lf.interface);
  s += f.extended ? fmt::format("{:08X}#", f.id) : fmt::format("{:03X}#", f.id);
  if (f.rtr) return s + (f.len ? fmt::format("R{}", f.len) : std::string("R"));
  for (std::size_t k = 0; k < f.len; ++k) s += fmt::format("{:02X}", f.data[k]);
  return s;
}

DriverResult<Capture> parse(std::string_view text, const std::string& name) {
  Capture cap;
  std::size_t line_no = 0;
  while (!text.empty()) {
    const auto nl = text.find('\n');
    const std::string_view line = trim(text.substr(0, nl));
    text = nl == std::string_view::npos ? std::string_view{} : text.substr(nl + 1);
    ++line_no;
    if (line.empty()) continue;
    if (line.front() == '#') {
      const std::string_view h = trim(line.substr(1));
      const auto colon = h.find(':');
      if (colon != std::string_view::npos)
        cap.header.emplace_back(std::string(h.substr(0, colon)),
                                std::string(trim(h.substr(colon + 1))));
      continue;
    }
    auto f = parse_line(line);
    if (!f)
      return driver_fail(f.error().code,
                         fmt::format("{}:{}: {}", name, line_no, f.error().message));
    cap.frames.push_back(std::move(*f));
  }
  return cap;
}

DriverResult<Capture> load(const std::string& path) {
  std::ifstream in(path);
  if (!in) return driver_fail(DriverErrc::port_unavailable, fmt::format("{}: cannot open", path));
  std::stringstream ss;
  ss << in.rdbuf();
  return parse(ss.str(), path);
}

DriverStatus replay(const std::vector<LoggedFrame>& frames, CanChannel& out, bool pace) {
  if (frames.empty()) return {};
  const MonoTime start = mono_now();
  const std::int64_t first_utc_ns = frames.front().utc_ns;
  for (const auto& f : frames) {
    if (pace) detail::sleep_until_mono(start + Nanos(f.utc_ns - first_utc_ns));
    if (auto w = out.write(f.frame, mono_now() + std::chrono::seconds(1)); !w) return w;
  }
  return {};
}

}  // namespace plumb::drivers::candump
