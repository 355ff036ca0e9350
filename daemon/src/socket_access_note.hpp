// SPDX-License-Identifier: Apache-2.0
// The socket's access note: a world-readable file beside the socket, "SOCKET.access", that
// names the configured groups and whether they exist. A user the socket's mode keeps out
// (connect: EACCES) cannot ask plumbd anything; plumbctl reads this note to name the group
// to join, or to say that the configured group does not exist (docs/protocol.md, Transport).
#pragma once

#include <string>

namespace plumb::daemon {

// Writes {"read_group", "read_group_exists", "admin_group", "admin_group_exists"} to
// socket_path + ".access" (mode 0644, replaced atomically); a failure is logged only.
void write_access_note(const std::string& socket_path, const std::string& read_group,
                       bool read_exists, const std::string& admin_group, bool admin_exists);
void remove_access_note(const std::string& socket_path);

}  // namespace plumb::daemon
