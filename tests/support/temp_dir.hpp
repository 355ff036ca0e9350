// SPDX-License-Identifier: Apache-2.0
// Test support: the one scratch-directory maker of the suite.
#pragma once

#include <string>

namespace plumb::testing {

// A fresh directory /tmp/<prefix>-XXXXXX (mkdtemp), removed with its contents on destruction
// unless PLUMB_KEEP_TEST_DIR is set (to read a failed test's logs).
class TempDir {
 public:
  explicit TempDir(const std::string& prefix = "plumb-test");
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  [[nodiscard]] const std::string& path() const { return path_; }
  [[nodiscard]] std::string operator/(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

}  // namespace plumb::testing
