// SPDX-License-Identifier: Apache-2.0
// Issue 14: an alarm added by a reload (docs/alarms.md "Restart"), against the real plumbd
// polling plumbsim. One configured before, removed by a reload and added back by another goes
// on from its stored state, as at a restart: still raised, not raised a second time. One
// never configured before starts as ok and is raised after its window and persistence, as at
// a first start (no raise without the persistence the configuration asks for).
#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>

#include "daemon_fixture.hpp"
#include "plumb/storage/reader.hpp"

namespace {

using json = nlohmann::json;
using plumb::testing::Daemon;
using plumb::testing::request;
using namespace std::chrono_literals;

// jy leans hypot(0.05, -0.03) = 0.058 deg (the fixture's scenario).
const char* kTiltA = R"(
[[alarm]]
id = "tilt-a"
kind = "tilt"
level = "L1"
alarm_limit = 0.02
window_s = 2.0
persistence_s = 1.0
)";
const char* kTiltNew = R"(
[[alarm]]
id = "tilt-new"
kind = "tilt"
level = "L1"
alarm_limit = 0.03
window_s = 2.0
persistence_s = 1.0
)";

template <class F>
bool eventually(F&& f, std::chrono::seconds limit = 30s) {
  const auto end = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < end) {
    if (f()) return true;
    std::this_thread::sleep_for(50ms);
  }
  return f();
}

json alarm(const Daemon& d, const std::string& id) {
  auto r = request(d.socket(), "alarms");
  if (!r || !r->value("ok", false)) return json();
  for (const auto& a : (*r)["result"]["alarms"])
    if (a["id"] == id) return a;
  return json();
}

// Stored alarm_raised events about `id`.
int raised(const Daemon& d, const std::string& id) {
  auto rd = plumb::storage::Reader::open(d.dir() / "state/plumb.db");
  if (!rd) return -1;
  auto evs = rd->events(0, std::numeric_limits<std::int64_t>::max(), 10000);
  if (!evs) return -1;
  int n = 0;
  for (const auto& e : *evs) {
    if (e.event.kind != plumb::storage::EventKind::alarm_raised) continue;
    const json j = json::parse(e.event.detail, nullptr, false);
    if (j.is_object() && j.value("id", "") == id) ++n;
  }
  return n;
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
  reload_with(d, base, std::string(kTiltA) + kTiltNew);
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
