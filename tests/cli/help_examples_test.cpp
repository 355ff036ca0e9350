// SPDX-License-Identifier: Apache-2.0
// Every plumbctl command's --help has an example line ("e.g. plumbctl ...", issue 13), and
// the time forms are listed where a command takes times.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <memory>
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

TEST(PlumbctlHelp, EveryCommandHasAnExample) {
  const std::vector<std::string> commands = {"status",
                                             "sensors",
                                             "latest",
                                             "tower",
                                             "tower set-reference",
                                             "tower history",
                                             "watch",
                                             "history",
                                             "events",
                                             "reload",
                                             "export",
                                             "probe",
                                             "calib solve",
                                             "calib show",
                                             "calib history",
                                             "calib apply",
                                             "calib rollback",
                                             "calib session start",
                                             "calib session mark",
                                             "calib session stop",
                                             "calib session add",
                                             "calib session show",
                                             "calib session list",
                                             "calib reprocess-status",
                                             "geodesy attitude",
                                             "geodesy observations",
                                             "geodesy plan",
                                             "plot",
                                             "plot history",
                                             "plot tower",
                                             "plot calib",
                                             "alarms",
                                             "alarms ack"};
  for (const auto& c : commands) {
    const std::string h = help_of(c);
    EXPECT_NE(h.find("e.g. plumbctl " + c.substr(0, c.find(' '))), std::string::npos)
        << "plumbctl " << c << " --help:\n"
        << h;
  }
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
