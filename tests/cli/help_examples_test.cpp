// SPDX-License-Identifier: Apache-2.0
// Every plumbctl command's --help has an example line ("e.g. plumbctl ...", issue 13), and
// the time forms are listed where a command takes times.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

namespace {

std::string help_of(const std::string& command) {
  const std::string cmd = std::string(PLUMBCTL_PATH) + " " + command + " --help 2>&1";
  std::unique_ptr<FILE, int (*)(FILE*)> p(popen(cmd.c_str(), "r"), pclose);
  std::string out;
  std::array<char, 4096> buf{};
  std::size_t n = 0;
  while (p && (n = fread(buf.data(), 1, buf.size(), p.get())) > 0) out.append(buf.data(), n);
  return out;
}

// The subcommands a --help lists under "Subcommands:" (two spaces, the name, the summary).
std::vector<std::string> subcommands_in(const std::string& help) {
  std::vector<std::string> out;
  std::istringstream in(help);
  bool listing = false;
  for (std::string line; std::getline(in, line);) {
    if (line == "Subcommands:") {
      listing = true;
    } else if (listing && line.size() > 2 && line.compare(0, 2, "  ") == 0 && line[2] != ' ') {
      out.push_back(line.substr(2, line.find(' ', 2) - 2));
    } else if (listing && !line.empty() && line[0] != ' ') {
      listing = false;
    }
  }
  return out;
}

// Every command plumbctl's help tree reaches, found from the binary (a command added later
// is checked without being listed here). A group that only chooses a subcommand ("Usage:
// ... SUBCOMMAND", not optional) runs nothing by itself and needs no example.
TEST(PlumbctlHelp, EveryCommandHasAnExample) {
  std::vector<std::string> todo = subcommands_in(help_of(""));
  std::vector<std::string> checked;
  while (!todo.empty()) {
    const std::string c = todo.back();
    todo.pop_back();
    const std::string h = help_of(c);
    for (const auto& sub : subcommands_in(h)) todo.push_back(c + " " + sub);
    const auto usage = h.find("Usage:");
    const std::string usage_line =
        usage == std::string::npos ? std::string() : h.substr(usage, h.find('\n', usage) - usage);
    const bool group = usage_line.ends_with(" SUBCOMMAND");
    if (group) continue;
    checked.push_back(c);
    EXPECT_NE(h.find("e.g. plumbctl " + c.substr(0, c.find(' '))), std::string::npos)
        << "plumbctl " << c << " --help:\n"
        << h;
  }
  // The walk itself works: it reached the commands of every level of the tree.
  for (const std::string c : {"status", "tower set-reference", "calib session add", "geodesy plan",
                              "plot calib", "alarms ack", "export"}) {
    EXPECT_NE(std::find(checked.begin(), checked.end(), c), checked.end()) << c;
  }
  EXPECT_GE(checked.size(), 32u);  // when this was written: 32, and 4 groups
}

// plot history's help says how the text chart draws the min/max band (docs/plots.md).
TEST(PlumbctlHelp, PlotHistorySaysHowTheBandIsDrawn) {
  const std::string h = help_of("plot history");
  EXPECT_NE(h.find("min..max as a band"), std::string::npos) << h;
  EXPECT_NE(h.find("cells it covers shaded \u2591, legend \u2591\u2591"), std::string::npos) << h;
  EXPECT_NE(h.find("Exit codes: 0 ok"), std::string::npos) << "the plot group's footer\n" << h;
}

TEST(PlumbctlHelp, TimeOptionsListTheAcceptedForms) {
  for (const std::string c : {"history", "export"}) {
    const std::string h = help_of(c);
    EXPECT_NE(h.find("RFC 3339"), std::string::npos) << h;
    EXPECT_NE(h.find("--local"), std::string::npos) << h;
  }
}

}  // namespace
