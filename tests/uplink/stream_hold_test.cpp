// SPDX-License-Identifier: Apache-2.0
// StreamTracker after a step of the wall clock back (docs/uplink.md "Clock steps"): the
// cursor goes back and is held there while acks come, a reconnection keeps the hold, and
// resume() sends everything after the held cursor again.
#include <gtest/gtest.h>

#include "plumb/uplink/stream.hpp"

namespace {

using plumb::uplink::Key;
using plumb::uplink::StreamTracker;

Key k(std::int64_t t, std::int64_t s = 1) { return Key{t, s}; }

TEST(UplinkStreamHold, CursorHeldBackUntilResumeThenEverythingAfterItAgain) {
  StreamTracker t(k(0));
  t.start(k(0));
  const auto a = t.sent({k(0), k(1000)}, 1, false);
  t.acked(a);
  ASSERT_EQ(t.cursor(), k(1000));
  (void)t.take_cursor_changed();

  // The clock goes back: rows will be stamped from 600 on; the cursor goes back to 590.
  t.hold_for_step(k(590));
  EXPECT_TRUE(t.held());
  EXPECT_EQ(t.cursor(), k(590));
  EXPECT_TRUE(t.take_cursor_changed()) << "the held cursor is to be stored";
  // Live data after the old read position still flows, and its acks do not move the cursor;
  // completed batches are dropped (memory stays bounded by what is in flight).
  auto live = t.live_span(k(1100));
  ASSERT_TRUE(live);
  EXPECT_EQ(live->from, k(1000));
  const auto b = t.sent(*live, 2, false);
  EXPECT_EQ(t.pending_batches(), 1u);
  t.acked(b);
  t.acked(b);
  EXPECT_EQ(t.cursor(), k(590));
  EXPECT_EQ(t.pending_batches(), 0u);
  EXPECT_EQ(t.in_flight(), 0u);
  // A gap found meanwhile does not move it either.
  t.skip_to(k(2000));
  EXPECT_EQ(t.cursor(), k(590));

  // A reconnection during the hold: the backlog is from the held cursor, the hold stays.
  t.start(k(1100));
  EXPECT_TRUE(t.held());
  auto back = t.backlog_span();
  ASSERT_TRUE(back);
  EXPECT_EQ(back->from, k(590));
  EXPECT_EQ(back->to, k(1100));

  // The clock is past the old read position: resume sends (590, head] again, and the cursor
  // moves over acknowledged batches as before.
  t.resume(k(1300));
  EXPECT_FALSE(t.held());
  back = t.backlog_span();
  ASSERT_TRUE(back);
  EXPECT_EQ(back->from, k(590));
  EXPECT_EQ(back->to, k(1300));
  const auto c = t.sent(*back, 1, true);
  t.acked(c);
  EXPECT_EQ(t.cursor(), k(1300));
}

TEST(UplinkStreamHold, AHoldNeverMovesTheCursorForward) {
  StreamTracker t(k(500));
  t.hold_for_step(k(800));
  EXPECT_EQ(t.cursor(), k(500));
  EXPECT_FALSE(t.take_cursor_changed());
  t.hold_for_step(k(300));  // a second step further back
  EXPECT_EQ(t.cursor(), k(300));
}

}  // namespace
