// SPDX-License-Identifier: Apache-2.0
// StreamTracker: the cursor passes only acknowledged rows, in key order; backlog and live
// stream after a reconnection; empty batches; gaps (docs/uplink.md "Store-and-forward").
#include "plumb/uplink/stream.hpp"

#include <gtest/gtest.h>

namespace {

using plumb::uplink::Key;
using plumb::uplink::Span;
using plumb::uplink::StreamTracker;

Key k(std::int64_t t, std::int64_t s = 1) { return Key{t, s}; }

TEST(UplinkStream, CursorMovesOnlyOverAcknowledgedBatchesInKeyOrder) {
  StreamTracker t(k(100));
  t.start(k(400));
  ASSERT_TRUE(t.in_backlog());
  auto span = t.backlog_span();
  ASSERT_TRUE(span);
  EXPECT_EQ(span->from, k(100));
  EXPECT_EQ(span->to, k(400));
  // Three batches: (100,200] in 2 messages, (200,300] in 1, (300,400] in 1.
  const auto b1 = t.sent({k(100), k(200)}, 2, true);
  const auto b2 = t.sent({k(200), k(300)}, 1, true);
  const auto b3 = t.sent({k(300), k(400)}, 1, true);
  EXPECT_FALSE(t.in_backlog());
  EXPECT_EQ(t.in_flight(), 4u);
  t.acked(b3);  // out of order: the cursor cannot pass the unacknowledged (100,300]
  t.acked(b2);
  EXPECT_EQ(t.cursor(), k(100));
  t.acked(b1);
  EXPECT_EQ(t.cursor(), k(100));  // one of two messages
  EXPECT_FALSE(t.take_cursor_changed());
  t.acked(b1);
  EXPECT_EQ(t.cursor(), k(400));
  EXPECT_TRUE(t.take_cursor_changed());
  EXPECT_FALSE(t.take_cursor_changed());
  EXPECT_EQ(t.in_flight(), 0u);
  EXPECT_EQ(t.pending_batches(), 0u);
  t.acked(b1);  // a stray duplicate acknowledgement changes nothing
  EXPECT_EQ(t.in_flight(), 0u);
}

TEST(UplinkStream, LiveDataFlowsDuringTheBacklogAndTheCursorJoinsThem) {
  StreamTracker t(k(0));
  t.start(k(1000));  // backlog (0, 1000]
  // New rows committed: the live stream reads after the head of the connection.
  auto live = t.live_span(k(1100));
  ASSERT_TRUE(live);
  EXPECT_EQ(live->from, k(1000));
  EXPECT_EQ(live->to, k(1100));
  const auto l1 = t.sent(*live, 1, false);
  t.acked(l1);
  EXPECT_EQ(t.cursor(), k(0));  // the backlog before it is not acknowledged yet
  auto back = t.backlog_span();
  ASSERT_TRUE(back);
  const auto b1 = t.sent({back->from, k(500)}, 1, true);  // a read limit cut it at 500
  ASSERT_TRUE(t.in_backlog());
  EXPECT_EQ(t.backlog_span()->from, k(500));
  const auto b2 = t.sent(*t.backlog_span(), 1, true);
  t.acked(b1);
  EXPECT_EQ(t.cursor(), k(500));
  t.acked(b2);
  EXPECT_EQ(t.cursor(), k(1100));  // backlog and the acknowledged live batch
  EXPECT_FALSE(t.live_span(k(1100)));
}

TEST(UplinkStream, AReconnectionSendsAgainFromTheCursor) {
  StreamTracker t(k(10));
  t.start(k(10));
  EXPECT_FALSE(t.in_backlog());
  const auto a = t.sent(*t.live_span(k(20)), 1, false);
  (void)t.sent(*t.live_span(k(30)), 1, false);
  t.acked(a);
  EXPECT_EQ(t.cursor(), k(20));
  // The connection is lost with (20, 30] unacknowledged; the next one starts at head 50.
  t.start(k(50));
  EXPECT_EQ(t.in_flight(), 0u);
  ASSERT_TRUE(t.backlog_span());
  EXPECT_EQ(t.backlog_span()->from, k(20));  // (20, 30] goes again: a QoS 1 duplicate at most
  EXPECT_EQ(t.backlog_span()->to, k(50));
  t.acked(a);  // an acknowledgement of the old connection is ignored
  EXPECT_EQ(t.cursor(), k(20));
}

TEST(UplinkStream, EmptyBatchesPassAtOnceAndDoNotPileUp) {
  StreamTracker t(k(0));
  t.start(k(100));
  const auto b = t.sent({k(0), k(50)}, 1, true);
  // The live stream finds nothing to send in many reads while the backlog is out.
  for (int i = 1; i <= 100; ++i) (void)t.sent({k(100 + i - 1), k(100 + i)}, 0, false);
  EXPECT_LE(t.pending_batches(), 3u);
  (void)t.sent({k(50), k(100)}, 0, true);
  EXPECT_EQ(t.cursor(), k(0));
  t.acked(b);
  EXPECT_EQ(t.cursor(), k(200));
}

TEST(UplinkStream, SkipToPassesRowsThatRetentionRemoved) {
  StreamTracker t(k(100));
  t.start(k(1000));
  t.skip_to(k(600));  // rows after 100 and before 600 were pruned before they were sent
  EXPECT_EQ(t.cursor(), k(600));
  ASSERT_TRUE(t.backlog_span());
  EXPECT_EQ(t.backlog_span()->from, k(600));
}

TEST(UplinkStream, FromNothingStoredEverythingIsBacklog) {
  StreamTracker t;
  t.start(k(5));
  ASSERT_TRUE(t.backlog_span());
  EXPECT_EQ(t.backlog_span()->from, Key::before_all());
  const auto b = t.sent(*t.backlog_span(), 1, true);
  t.acked(b);
  EXPECT_EQ(t.cursor(), k(5));
}

}  // namespace
