// SPDX-License-Identifier: Apache-2.0
// Issue 13: the advice on a refused connection names plumbd's configured read group (from
// the access note beside the socket), never the socket file's fallback group.
#include "permission_hint.hpp"

#include <gtest/gtest.h>
#include <stdlib.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "temp_dir.hpp"

namespace {

// A scratch directory for the socket and its access note.
struct Dir : plumb::testing::TempDir {
  Dir() : TempDir("plumb-hint") {}
};

// The hint for d/plumbd.sock with the access note `note_json` beside it.
std::string hint_with_note(const Dir& d, const std::string& note_json) {
  const std::string sock = d / "plumbd.sock";
  std::ofstream(sock + ".access") << note_json;
  return plumbctl::permission_hint(sock);
}

TEST(PermissionHint, NamesTheConfiguredGroup) {
  Dir d;
  const auto h = hint_with_note(
      d,
      R"({"read_group":"plumb","read_group_exists":true,"admin_group":"plumb-admin","admin_group_exists":true})");
  EXPECT_NE(h.find("join the group 'plumb' (sudo usermod -aG plumb $USER"), std::string::npos) << h;
}

TEST(PermissionHint, SaysWhenTheConfiguredGroupDoesNotExist) {
  Dir d;
  const auto h = hint_with_note(
      d,
      R"({"read_group":"plumb","read_group_exists":false,"admin_group":"plumb-admin","admin_group_exists":false})");
  EXPECT_NE(h.find("socket.read_group 'plumb' does not exist on this machine"), std::string::npos)
      << h;
  EXPECT_NE(h.find("groupadd plumb"), std::string::npos) << h;
  EXPECT_EQ(h.find("'root'"), std::string::npos) << h;
}

TEST(PermissionHint, WithoutANoteNamesTheSettingNotTheFileGroup) {
  Dir d;
  const auto h = plumbctl::permission_hint(d / "plumbd.sock");
  EXPECT_NE(h.find("socket.read_group (default 'plumb'"), std::string::npos) << h;
  EXPECT_EQ(h.find("'root'"), std::string::npos) << h;
}

}  // namespace
