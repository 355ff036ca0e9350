// SPDX-License-Identifier: Apache-2.0
// Replay regression: tests/captures/*.cap (frames from manuals) decoded against goldens.
//
// PLUMB_UPDATE_GOLDENS=1 rewrites every NAME.cap.golden from the current decoders.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "plumb/drivers/bcd_codec.hpp"
#include "plumb/drivers/modbus_codec.hpp"
#include "plumb/drivers/presets.hpp"

namespace plumb::drivers {
namespace {

namespace fs = std::filesystem;

std::vector<std::uint8_t> parse_hex(const std::string& text) {
  std::vector<std::uint8_t> out;
  std::istringstream in(text);
  std::string byte;
  while (in >> byte) out.push_back(static_cast<std::uint8_t>(std::stoul(byte, nullptr, 16)));
  return out;
}

std::string error_text(const DriverError& e) {
  return fmt::format("error {}{}", to_string(e.code),
                     e.modbus_exception ? fmt::format(" exception={}", e.modbus_exception) : "");
}

// Decodes one capture into the golden text.
std::string decode_capture(const fs::path& path) {
  std::ifstream in(path);
  std::string line, driver, out;
  bool header_ok[4] = {false, false, false, false};
  modbus::ReadRequest last_request;
  while (std::getline(in, line)) {
    if (line.rfind("# Driver: ", 0) == 0) driver = line.substr(10);
    if (line.rfind("# Device: ", 0) == 0) header_ok[0] = true;
    if (line.rfind("# Bus: ", 0) == 0) header_ok[1] = true;
    if (line.rfind("# Date: ", 0) == 0) header_ok[2] = true;
    if (line.rfind("# Source: ", 0) == 0) header_ok[3] = true;
    if (line.empty() || line[0] == '#') continue;
    const bool request = line[0] == '>';
    const auto bytes = parse_hex(line.substr(1));
    auto proto = protocol_of(driver);
    if (!proto) return "error: no or unknown # Driver: header\n";
    if (*proto == kProtocolModbus) {
      auto cfg = resolve_modbus_sensor({"replay", driver, -1, {}});
      if (!cfg) return "error: " + cfg.error().message + "\n";
      if (request) {
        auto r = modbus::decode_read_request(bytes);
        if (!r) {
          out += "> " + error_text(r.error()) + "\n";
          continue;
        }
        last_request = *r;
        out += fmt::format("> address={} function={:#04x} start={:#06x} count={}\n", r->address,
                           r->function, r->start, r->count);
      } else {
        auto regs = modbus::decode_read_response(bytes, last_request.address, last_request.function,
                                                 last_request.count);
        if (!regs) {
          out += "< " + error_text(regs.error()) + "\n";
          continue;
        }
        auto axes = modbus::decode_axes(cfg->map, last_request.start, *regs);
        if (!axes) {
          out += "< " + error_text(axes.error()) + "\n";
          continue;
        }
        out += fmt::format(
            "< x_deg={:+.6f} y_deg={:+.6f}{}\n", axes->x_deg, axes->y_deg,
            axes->temperature_c ? fmt::format(" temperature_c={:+.3f}", *axes->temperature_c) : "");
      }
    } else {
      auto cfg = resolve_bcd_sensor({"replay", driver, -1, {}});
      if (!cfg) return "error: " + cfg.error().message + "\n";
      if (request) {
        auto f = bcd::decode_frame(cfg->framing, bytes);
        if (!f) {
          out += "> " + error_text(f.error()) + "\n";
          continue;
        }
        out += fmt::format("> address={} command={:#04x} data_bytes={}\n", f->address, f->command,
                           f->data.size());
      } else {
        auto v = bcd::decode_read_xy_reply(cfg->framing, cfg->layout, cfg->address, bytes);
        if (!v) {
          out += "< " + error_text(v.error()) + "\n";
          continue;
        }
        out += fmt::format(
            "< x_deg={:+.6f} y_deg={:+.6f}{}\n", v->x_deg, v->y_deg,
            v->temperature_c ? fmt::format(" temperature_c={:+.3f}", *v->temperature_c) : "");
      }
    }
  }
  for (bool ok : header_ok)
    if (!ok) return "error: header needs # Device:, # Bus:, # Date: and # Source:\n" + out;
  return out;
}

TEST(Replay, EveryCaptureMatchesItsGolden) {
  const fs::path dir = fs::path(PLUMB_SOURCE_DIR) / "tests" / "captures";
  const bool update = std::getenv("PLUMB_UPDATE_GOLDENS") != nullptr;
  int n = 0;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.path().extension() != ".cap") continue;
    ++n;
    const std::string got = decode_capture(entry.path());
    const fs::path golden = entry.path().string() + ".golden";
    if (update) {
      std::ofstream(golden) << got;
      continue;
    }
    std::ifstream g(golden);
    ASSERT_TRUE(g) << golden << " missing (run with PLUMB_UPDATE_GOLDENS=1)";
    std::stringstream want;
    want << g.rdbuf();
    EXPECT_EQ(got, want.str()) << entry.path();
    EXPECT_EQ(got.find("error"), std::string::npos) << entry.path() << ":\n" << got;
  }
  EXPECT_GE(n, 5);
}

}  // namespace
}  // namespace plumb::drivers
