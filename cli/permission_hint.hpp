// SPDX-License-Identifier: Apache-2.0
// What plumbctl says when the socket's mode keeps the user out (connect: EACCES): the group
// plumbd is configured with (socket.read_group), read from the daemon's access note beside
// the socket (SOCKET.access, docs/protocol.md "Transport"), and what to do when that group
// does not exist. Never the socket file's own group: when the configured group is missing
// the file keeps the daemon's group (root), which is no advice.
#pragma once

#include <string>

namespace plumbctl {

std::string permission_hint(const std::string& socket_path);

}  // namespace plumbctl
