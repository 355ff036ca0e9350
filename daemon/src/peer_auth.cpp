// SPDX-License-Identifier: Apache-2.0
// Peer credentials of a Unix socket and the access they grant (peer_auth.hpp).
#include "plumb/daemon/peer_auth.hpp"

#include <fmt/format.h>
#include <grp.h>
#include <pwd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#ifndef SO_PEERGROUPS
#define SO_PEERGROUPS 59  // Linux 4.13, include/uapi/asm-generic/socket.h
#endif

namespace plumb::daemon {

bool PeerCredentials::in_group(gid_t g) const {
  return gid == g || std::find(groups.begin(), groups.end(), g) != groups.end();
}

std::string PeerCredentials::describe() const {
  std::string name = "?";
  passwd pw{};
  passwd* found = nullptr;
  char buf[1024];
  if (getpwuid_r(uid, &pw, buf, sizeof buf, &found) == 0 && found != nullptr) name = pw.pw_name;
  return fmt::format("uid {} ({}) gid {} pid {}", uid, name, gid, pid);
}

Result<PeerCredentials> peer_credentials(int fd) {
  ucred cred{};
  socklen_t len = sizeof cred;
  if (getsockopt(fd, SOL_SOCKET, SO_PEERCRED, &cred, &len) != 0) {
    return fail(Errc::io_error, fmt::format("SO_PEERCRED: {}", std::strerror(errno)));
  }
  PeerCredentials p;
  p.pid = cred.pid;
  p.uid = cred.uid;
  p.gid = cred.gid;
  // SO_PEERGROUPS answers ERANGE with the needed length when the buffer is too small.
  std::vector<gid_t> groups(64);
  for (int attempt = 0; attempt < 3; ++attempt) {
    socklen_t glen = static_cast<socklen_t>(groups.size() * sizeof(gid_t));
    if (getsockopt(fd, SOL_SOCKET, SO_PEERGROUPS, groups.data(), &glen) == 0) {
      groups.resize(glen / sizeof(gid_t));
      p.groups = std::move(groups);
      return p;
    }
    if (errno != ERANGE) {
      return fail(Errc::io_error, fmt::format("SO_PEERGROUPS: {}", std::strerror(errno)));
    }
    groups.resize(glen / sizeof(gid_t) + 1);
  }
  return fail(Errc::io_error, "SO_PEERGROUPS: the group list keeps growing");
}

AccessGroups resolve_groups(const std::string& read_group, const std::string& admin_group) {
  AccessGroups g;
  g.read_name = read_group;
  g.admin_name = admin_group;
  auto lookup = [](const std::string& name) -> std::optional<gid_t> {
    if (name.empty()) return std::nullopt;
    group gr{};
    group* found = nullptr;
    std::vector<char> buf(16384);
    if (getgrnam_r(name.c_str(), &gr, buf.data(), buf.size(), &found) == 0 && found != nullptr) {
      return gr.gr_gid;
    }
    return std::nullopt;
  };
  g.read_gid = lookup(read_group);
  g.admin_gid = lookup(admin_group);
  g.daemon_uid = ::geteuid();
  return g;
}

PeerAccess access_for(const PeerCredentials& peer, const AccessGroups& groups) {
  if (peer.uid == 0) return PeerAccess::change;
  if (groups.daemon_uid && peer.uid == *groups.daemon_uid) return PeerAccess::change;
  if (groups.admin_gid && peer.in_group(*groups.admin_gid)) return PeerAccess::change;
  if (groups.read_gid && peer.in_group(*groups.read_gid)) return PeerAccess::read;
  return PeerAccess::none;
}

}  // namespace plumb::daemon
