// SPDX-License-Identifier: Apache-2.0
// plumbctl's advice on a refused connection (permission_hint.hpp).
#include "permission_hint.hpp"

#include <fmt/format.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

namespace plumbctl {

std::string permission_hint(const std::string& socket_path) {
  std::ifstream in(socket_path + ".access");
  std::stringstream text;
  text << in.rdbuf();
  const auto note = nlohmann::json::parse(text.str(), nullptr, false);
  if (!in || note.is_discarded() || !note.is_object() || !note.contains("read_group") ||
      !note["read_group"].is_string()) {
    return fmt::format(
        "permission denied on {}: reading needs root or membership of plumbd's socket.read_group "
        "(default 'plumb'; see its configuration, or its log as root)",
        socket_path);
  }
  const std::string group = note["read_group"].get<std::string>();
  if (!note.value("read_group_exists", true)) {
    return fmt::format(
        "permission denied on {}: plumbd's socket.read_group '{}' does not exist on this machine, "
        "so only root may connect: create it (sudo groupadd {}, or sudo systemd-sysusers), "
        "restart plumbd, then sudo usermod -aG {} $USER and log in again",
        socket_path, group, group, group);
  }
  return fmt::format(
      "permission denied on {}: join the group '{}' (sudo usermod -aG {} $USER, then log in "
      "again)",
      socket_path, group, group);
}

}  // namespace plumbctl
