// SPDX-License-Identifier: Apache-2.0
// The socket's access note (socket_access_note.hpp).
#include "socket_access_note.hpp"

#include <fcntl.h>
#include <spdlog/spdlog.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <nlohmann/json.hpp>

namespace plumb::daemon {

void write_access_note(const std::string& socket_path, const std::string& read_group,
                       bool read_exists, const std::string& admin_group, bool admin_exists) {
  const std::string path = socket_path + ".access";
  const std::string tmp = path + ".tmp";
  const std::string text = nlohmann::ordered_json{{"read_group", read_group},
                                                  {"read_group_exists", read_exists},
                                                  {"admin_group", admin_group},
                                                  {"admin_group_exists", admin_exists}}
                               .dump() +
                           "\n";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    spdlog::debug("socket: access note {}: {}", tmp, std::strerror(errno));
    return;
  }
  const bool written = ::write(fd, text.data(), text.size()) == static_cast<ssize_t>(text.size());
  (void)::fchmod(fd, 0644);  // not narrowed by the umask
  ::close(fd);
  if (!written || std::rename(tmp.c_str(), path.c_str()) != 0) {
    spdlog::debug("socket: access note {}: {}", path, std::strerror(errno));
    ::unlink(tmp.c_str());
  }
}

void remove_access_note(const std::string& socket_path) {
  ::unlink((socket_path + ".access").c_str());
}

}  // namespace plumb::daemon
