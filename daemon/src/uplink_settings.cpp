// SPDX-License-Identifier: Apache-2.0
// What the uplink service takes from [uplink] besides the broker's address: the back-off of
// its reconnections and the password, from a file or a systemd credential
// (uplink_settings.hpp; docs/uplink.md §5 "Reconnecting, credentials, memory").
#include "uplink_settings.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <fstream>

#include "plumb/time.hpp"

namespace plumb::daemon {

uplink::BackoffOptions backoff_options(const config::Uplink& u) {
  uplink::BackoffOptions b;
  b.initial = std::chrono::seconds(u.reconnect_initial_s);
  b.max = std::chrono::seconds(u.reconnect_max_s);
  b.auth_initial = std::chrono::seconds(u.auth_retry_s);
  b.seed = static_cast<std::uint64_t>(getpid());
  return b;
}

Result<std::string> read_password(const config::Uplink& u) {
  std::string path = u.password_file;
  if (!u.password_credential.empty()) {
    const char* dir = std::getenv("CREDENTIALS_DIRECTORY");
    if (dir == nullptr || *dir == '\0') {
      return fail(Errc::not_found,
                  fmt::format("uplink.password_credential {}: $CREDENTIALS_DIRECTORY is not set "
                              "(systemd LoadCredential=, see docs/uplink.md)",
                              u.password_credential));
    }
    path = fmt::format("{}/{}", dir, u.password_credential);
  }
  if (path.empty()) return std::string();
  std::ifstream in(path);
  if (!in)
    return fail(Errc::io_error, fmt::format("password file {}: {}", path, std::strerror(errno)));
  std::string line;
  std::getline(in, line);
  if (!line.empty() && line.back() == '\r') line.pop_back();
  return line;
}

}  // namespace plumb::daemon
