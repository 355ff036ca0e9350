// SPDX-License-Identifier: Apache-2.0
// Who is on the other end of a socket connection (SO_PEERCRED, SO_PEERGROUPS) and what the
// socket protocol lets that peer do: read for root and the read group, change for root, the
// daemon's own user and the admin group (docs/protocol.md "Authorisation"). Nothing the client says
// counts.
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "plumb/result.hpp"

namespace plumb::daemon {

struct PeerCredentials {
  pid_t pid = 0;
  uid_t uid = 0;
  gid_t gid = 0;              // primary group
  std::vector<gid_t> groups;  // supplementary groups (SO_PEERGROUPS)
  [[nodiscard]] bool in_group(gid_t g) const;
  [[nodiscard]] std::string describe() const;  // "uid 1001 (name) pid 42"
};

// Reads the credentials of a connected AF_UNIX stream socket's peer.
Result<PeerCredentials> peer_credentials(int fd);

enum class PeerAccess : std::uint8_t { none, read, change };

// The groups named in the configuration, resolved to ids (absent: no such group here).
struct AccessGroups {
  std::string read_name;
  std::string admin_name;
  std::optional<gid_t> read_gid;
  std::optional<gid_t> admin_gid;
  // The daemon's own user (resolve_groups sets geteuid()): a peer running as that user could
  // open the database and the configuration anyway, so it has change access like root. This
  // is what lets `scripts/demo` run as an ordinary user.
  std::optional<uid_t> daemon_uid;
};
AccessGroups resolve_groups(const std::string& read_group, const std::string& admin_group);

PeerAccess access_for(const PeerCredentials& peer, const AccessGroups& groups);

}  // namespace plumb::daemon
