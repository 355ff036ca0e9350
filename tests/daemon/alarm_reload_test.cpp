// SPDX-License-Identifier: Apache-2.0
// Issue 14: an alarm added by a reload (docs/alarms.md "Restart"), against the real plumbd
// polling plumbsim. One configured before, removed by a reload and added back by another goes
// on from its stored state, as at a restart: still raised, not raised a second time. One
// never configured before starts as ok and is raised after its window and persistence, as at
// a first start (no raise without the persistence the configuration asks for).
#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "alarm_queries.hpp"
#include "daemon_fixture.hpp"
#include "plumb/storage/reader.hpp"
#include "wait.hpp"

namespace {

using json = nlohmann::json;
using namespace plumb::testing;  // the support library (tests/support)
using namespace std::chrono_literals;

// jy leans hypot(0.05, -0.03) = 0.058 deg (the fixture's scenario).
const std::string kTiltA = "\n" + alarm_toml("tilt-a", "tilt", "L1", 0.02, 2.0, 1.0);
const std::string kTiltNew = "\n" + alarm_toml("tilt-new", "tilt", "L1", 0.03, 2.0, 1.0);

// Polls every 50 ms for at most `limit`.
template <class F>
bool eventually(F&& f, std::chrono::seconds limit = 30s) {
  return plumb::testing::eventually(f, limit, 50ms);
}

// The `alarms` entry of `id`, null when not listed.
json alarm(const Daemon& d, const std::string& id) {
  return listed_alarm(d.socket(), id).value_or(json());
}

// Stored alarm_raised events about `id`.
int raised(const Daemon& d, const std::string& id) {
  return stored_alarm_events(d.dir() / "state/plumb.db", plumb::storage::EventKind::alarm_raised,
                             id);
}

// Replaces the alarm tables of the configuration (after its [socket] table) and reloads.
void reload_with(const Daemon& d, const std::string& base, const std::string& alarms) {
  std::ofstream(d.dir() / "plumbd.toml") << base << alarms;
  auto r = request(d.socket(), "reload", {}, 30s);
  ASSERT_TRUE(r && r->value("ok", false)) << (r ? r->dump() : "no reply");
}

TEST(AlarmReload, ReAddedAlarmGoesOnFromItsStoredStateANewOneStartsOk) {
  Daemon d(kTiltA);
  ASSERT_TRUE(d.ready()) << d.log();
  std::string base = plumb::testing::read_file(d.dir() / "plumbd.toml");
  base = base.substr(0, base.find(kTiltA));
  ASSERT_TRUE(eventually([&] { return alarm(d, "tilt-a").value("state", "") == "alarm"; }))
      << d.log();
  ASSERT_TRUE(eventually([&] { return raised(d, "tilt-a") == 1; }));

  // Removed: not listed any more; its stored row stays.
  reload_with(d, base, "");
  EXPECT_TRUE(alarm(d, "tilt-a").is_null());
  // Added back, with a new one: tilt-a is raised at once (its stored state), tilt-new is ok.
  reload_with(d, base, kTiltA + kTiltNew);
  EXPECT_EQ(alarm(d, "tilt-a").value("state", ""), "alarm") << alarm(d, "tilt-a").dump();
  EXPECT_EQ(alarm(d, "tilt-new").value("state", ""), "ok") << alarm(d, "tilt-new").dump();
  // tilt-new is raised after its window and persistence, once; by then tilt-a has been
  // evaluated on fresh values for longer than its own persistence and is still the one raise.
  ASSERT_TRUE(eventually([&] { return alarm(d, "tilt-new").value("state", "") == "alarm"; }))
      << d.log();
  EXPECT_TRUE(eventually([&] { return raised(d, "tilt-new") == 1; }));
  EXPECT_EQ(alarm(d, "tilt-a").value("state", ""), "alarm");
  EXPECT_EQ(raised(d, "tilt-a"), 1) << "raised again after the reload";
  EXPECT_NE(d.log().find("alarm tilt-a: added by the reload, goes on from its stored state alarm"),
            std::string::npos)
      << d.log();
}

}  // namespace
