// SPDX-License-Identifier: Apache-2.0
// Issue 13: the calibration rollback history (rollback.hpp) — each rollback one step further
// back, --to ID, --to none, an apply after a rollback — as a pure replay and through the real
// writer; and the boot record's own event kind, old `power_cycle` boot rows read as `boot`.
#include "plumb/storage/rollback.hpp"

#include <gtest/gtest.h>

#include <limits>

#include "plumb/storage/reader.hpp"
#include "plumb/storage/sqlite.hpp"
#include "plumb/storage/writer.hpp"
#include "test_util.hpp"

namespace {

using namespace plumb::storage;
using namespace std::chrono_literals;

CalibrationActivation act(std::int64_t id, const std::string& reason) {
  CalibrationActivation a;
  a.calibration_id = id;
  a.reason = reason;
  return a;
}

std::int64_t step(const std::vector<CalibrationActivation>& rows,
                  std::optional<std::int64_t> to = std::nullopt) {
  auto p = plan_rollback(rows, to);
  EXPECT_TRUE(p) << p.error().message;
  return p ? p->target_id : -1;
}

TEST(CalibRollbackPlan, EachRollbackStepsOneFurtherBack) {
  std::vector<CalibrationActivation> rows{act(1, "survey"), act(2, "re-survey"), act(3, "fix")};
  EXPECT_EQ(step(rows), 2);
  rows.push_back(act(2, "rollback"));
  EXPECT_EQ(step(rows), 1);  // not back to 3: that was the old toggle
  rows.push_back(act(1, "rollback"));
  auto none = plan_rollback(rows, std::nullopt);
  ASSERT_FALSE(none);
  EXPECT_NE(none.error().message.find("calibration 1 is the first"), std::string::npos);
  EXPECT_NE(none.error().message.find("--to none"), std::string::npos);
}

TEST(CalibRollbackPlan, ToAVersionOrNoneAndApplyAfterRollback) {
  std::vector<CalibrationActivation> rows{act(1, "a"), act(2, "b"), act(3, "c")};
  auto to1 = plan_rollback(rows, 1);
  ASSERT_TRUE(to1);
  EXPECT_EQ(to1->target_id, 1);
  EXPECT_EQ(to1->reason, "rollback to 1");
  rows.push_back(act(1, to1->reason));
  EXPECT_FALSE(plan_rollback(rows, std::nullopt));  // 1 is the first again
  auto off = plan_rollback(rows, 0);
  ASSERT_TRUE(off);
  EXPECT_EQ(off->reason, "rollback to none");
  rows.push_back(act(0, off->reason));
  EXPECT_FALSE(plan_rollback(rows, std::nullopt));  // nothing is active
  EXPECT_FALSE(plan_rollback(rows, 0));             // none is active already
  // --to a calibration above the position goes forward to it.
  EXPECT_EQ(step(rows, 3), 3);
  rows.push_back(act(3, "rollback to 3"));
  EXPECT_EQ(step(rows), 2);
  // An apply after a rollback drops what was rolled back (as an undo stack): 1, 2, [3 undone], 4.
  std::vector<CalibrationActivation> undo{act(1, "a"), act(2, "b"), act(3, "c"), act(2, "rollback"),
                                          act(4, "d")};
  EXPECT_EQ(step(undo), 2);
  undo.push_back(act(2, "rollback"));
  EXPECT_EQ(step(undo), 1);
}

TEST(CalibRollbackPlan, OldTogglingRowsReplayToWhatWasActivated) {
  // Before issue 13 a second rollback toggled forward again: 1, 2, rollback->1, rollback->2.
  const std::vector<CalibrationActivation> rows{act(1, "a"), act(2, "b"), act(1, "rollback"),
                                                act(2, "rollback")};
  EXPECT_EQ(step(rows), 1);  // 2 is active; one step back is 1
}

WriterOptions options(const std::filesystem::path& db) {
  return test::batched_options(db, "rollback-boot", 20ms);
}

Calibration additive(double k) {
  Calibration c;
  c.sensor_id = "s1";
  c.model = "additive";
  c.parameters = {{"pitch_correction_deg", k, 0.001}, {"roll_correction_deg", -k, 0.001}};
  c.applied_by = "alice";
  return c;
}

TEST(CalibRollbackWriter, HistoryToAndNoneAreActivations) {
  test::ScratchDir dir;
  auto w = Writer::start(options(dir.db()));
  std::vector<std::int64_t> ids;
  for (double k : {0.1, 0.2, 0.3}) {
    auto id = w->add_calibration(additive(k), true, "survey").get();
    ASSERT_TRUE(id) << id.error().message;
    ids.push_back(*id);
  }
  auto r = Reader::open(dir.db());
  ASSERT_TRUE(r);
  auto back = w->rollback_calibration("s1", "bob").get();
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(*back, ids[1]);
  back = w->rollback_calibration("s1", "bob").get();
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(*back, ids[0]);
  EXPECT_EQ(*r->active_calibration("s1"), ids[0]);
  auto first = w->rollback_calibration("s1", "bob").get();
  ASSERT_FALSE(first);
  EXPECT_NE(first.error().message.find("nothing earlier"), std::string::npos)
      << first.error().message;
  back = w->rollback_calibration("s1", "bob", ids[2]).get();
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(*r->active_calibration("s1"), ids[2]);
  back = w->rollback_calibration("s1", "bob", 0).get();
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(*back, 0);
  EXPECT_EQ(*r->active_calibration("s1"), 0);
  auto foreign = w->rollback_calibration("s1", "bob", 999).get();
  ASSERT_FALSE(foreign);
  EXPECT_NE(foreign.error().message.find("has no calibration 999"), std::string::npos);
  auto acts = r->activations("s1");
  ASSERT_TRUE(acts);
  ASSERT_EQ(acts->size(), 7u);  // 3 applies, 2 steps back, --to, --to none
  EXPECT_EQ((*acts)[3].reason, "rollback");
  EXPECT_EQ((*acts)[5].reason, "rollback to " + std::to_string(ids[2]));
  EXPECT_EQ((*acts)[6].reason, "rollback to none");
  EXPECT_EQ((*acts)[6].calibration_id, 0);
  EXPECT_EQ((*acts)[6].activated_by, "bob");
}

TEST(StorageEventKinds, BootHasItsOwnKindAndOldBootRowsReadAsBoot) {
  test::ScratchDir dir;
  {
    auto w = Writer::start(options(dir.db()));
    ASSERT_TRUE(w->enqueue(Event{plumb::now(), EventKind::daemon_start, "", ""}));
    w->stop();  // one last commit: the boot event and this one
  }
  // Rows as a database before issue 13 holds them: the boot as power_cycle, a sensor's power
  // switch cycle as power_cycle with its sensor (new meaning).
  {
    auto db = Db::open(dir.db().string(), SQLITE_OPEN_READWRITE);
    ASSERT_TRUE(db);
    ASSERT_TRUE(
        db->exec("INSERT INTO events(utc_ns, mono_ns, kind, sensor, detail) VALUES "
                 "(1, 1, 'power_cycle', '', 'boot 1234-old'), "
                 "(2, 2, 'power_cycle', 's1', 'power_cycle: switched off')"));
  }
  auto r = Reader::open(dir.db());
  ASSERT_TRUE(r);
  auto ev = r->events(0, std::numeric_limits<std::int64_t>::max());
  ASSERT_TRUE(ev);
  int boots = 0, cycles = 0;
  for (const auto& e : *ev) {
    if (e.event.kind == EventKind::boot) {
      ++boots;
      EXPECT_EQ(e.event.detail.rfind("boot ", 0), 0u) << e.event.detail;
    }
    if (e.event.kind == EventKind::power_cycle) {
      ++cycles;
      EXPECT_EQ(e.event.sensor_id, "s1");
    }
  }
  EXPECT_EQ(boots, 2);  // the old row and the writer's own ("boot rollback-boot")
  EXPECT_EQ(cycles, 1);
  EXPECT_STREQ(to_string(EventKind::boot), "boot");
  EXPECT_EQ(event_kind_from_string("boot"), EventKind::boot);
  EXPECT_EQ(event_kind_from_string("power_cycle"), EventKind::power_cycle);
}

}  // namespace
