// SPDX-License-Identifier: Apache-2.0
// Warnings about devices a valid configuration names but this machine lacks now
// (config.hpp, device_warnings): plumbd --check-config prints them and still exits 0.
#include <fmt/format.h>
#include <sys/stat.h>

#include <cerrno>
#include <cstring>

#include "plumb/config/config.hpp"

namespace plumb::config {

std::vector<std::string> device_warnings(const Config& cfg) {
  std::vector<std::string> out;
  for (const auto& b : cfg.buses) {
    if (is_can_protocol(b.protocol)) continue;  // interfaces, not device files
    const std::string& dev = b.options.serial.device;
    if (dev.empty()) continue;
    struct stat st {};
    if (::stat(dev.c_str(), &st) == 0) continue;
    const int e = errno;
    out.push_back(fmt::format(
        "{}:{}: key '{}.device': warning: serial device {} {} now; plumbd starts anyway and "
        "retries the port (an adapter plugged in later is used)",
        cfg.source, line_of_key(b, "device"), b.key, dev,
        e == ENOENT ? std::string("does not exist")
                    : fmt::format("cannot be read ({})", std::strerror(e))));
  }
  return out;
}

}  // namespace plumb::config
