// SPDX-License-Identifier: Apache-2.0
// An unsynchronised wall clock is visible (issue 13): the real plumbd with adjtimex(2)
// answered by an LD_PRELOAD shim (clock_unsync_shim.cpp) that a file switches. status (JSON
// and text) says so, an event `clock_sync` is stored at each change, and the samples carry
// quality bit 4 (kQualityClockUnsynced, 16) while it lasts (docs/conventions.md §8).
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "daemon_fixture.hpp"
#include "plumb/reading.hpp"
#include "wait.hpp"

namespace {

using json = nlohmann::json;
using plumb::testing::Daemon;
using namespace std::chrono_literals;

using plumb::testing::eventually;

json call(const Daemon& d, const std::string& method, const json& params = json::object()) {
  auto r = plumb::testing::request(d.socket(), method, params, 5s);
  return r ? *r : json();
}

std::size_t clock_events(const Daemon& d) {
  const auto e = call(d, "events", {{"kinds", {"clock_sync"}}});
  return e.value("ok", false) ? e["result"]["events"].size() : 0;
}

std::string status_text(const Daemon& d) {
  const std::string out = d.dir() / "st.out";
  const std::string cmd = "'" + std::string(PLUMBCTL_PATH) + "' status --socket '" + d.socket() +
                          "' > '" + out + "' 2>&1";
  (void)std::system(cmd.c_str());
  return plumb::testing::read_file(out);
}

TEST(ClockSync, UnsynchronisedClockShowsInStatusAndEvents) {
  plumb::testing::TempDir flag_dir;
  const std::string flag = flag_dir / "unsync";
  std::ofstream(flag) << "1";
  const Daemon d("", {{"LD_PRELOAD", PLUMB_CLOCK_UNSYNC_SHIM},
                      {"PLUMB_CLOCK_UNSYNC_FILE", flag},
                      // An ASan build of plumbd accepts a preloaded library ahead of its runtime.
                      {"ASAN_OPTIONS", "verify_asan_link_order=0"}});
  ASSERT_TRUE(d.ready()) << d.log();

  json st = call(d, "status");
  ASSERT_TRUE(st.value("ok", false)) << st.dump();
  EXPECT_FALSE(st["result"]["health"]["clock_synchronised"].get<bool>());
  EXPECT_TRUE(st["result"]["health"]["clock_unsynchronised_since_utc_ns"].is_number());
  const std::string text = status_text(d);
  EXPECT_NE(text.find("clock UNSYNCHRONISED since"), std::string::npos) << text;
  const auto latest = call(d, "latest");
  ASSERT_TRUE(latest.value("ok", false));
  EXPECT_NE(
      latest["result"]["samples"][0]["quality"].get<std::uint32_t>() & plumb::kQualityClockUnsynced,
      0u);
  // Stored at the start already (an unsynchronised start is news), once.
  ASSERT_TRUE(eventually([&] { return clock_events(d) == 1; })) << d.log();

  // Synchronised: after the next adjtimex read (every 10 s at most), status and a second event.
  std::ofstream(flag) << "0";
  ASSERT_TRUE(eventually([&] {
    const auto s = call(d, "status");
    return s.value("ok", false) && s["result"]["health"]["clock_synchronised"].get<bool>();
  })) << d.log();
  EXPECT_TRUE(call(d, "status")["result"]["health"]["clock_unsynchronised_since_utc_ns"].is_null());
  ASSERT_TRUE(eventually([&] { return clock_events(d) == 2; })) << d.log();
  const auto ev = call(d, "events", {{"kinds", {"clock_sync"}}});
  EXPECT_NE(ev["result"]["events"][1]["detail"].get<std::string>().find("synchronised"),
            std::string::npos);
  EXPECT_EQ(status_text(d).find("UNSYNCHRONISED"), std::string::npos);
  EXPECT_NE(d.log().find("wall clock unsynchronised"), std::string::npos);
}

}  // namespace
