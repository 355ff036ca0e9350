// SPDX-License-Identifier: Apache-2.0
// The cursor and backlog logic of one uplink stream (docs/uplink.md "Store-and-forward").
//
// The database is the outbox: a stream's rows are read in key order after its cursor, the
// last key up to which everything was acknowledged by the broker. A (re)connection splits the
// rows into the backlog (after the cursor, up to the newest row at that moment) and the live
// stream (after it): both are read and published meanwhile, the backlog at a capped rate, so
// new data keeps flowing after an outage. Each read is a batch covering a key span (from, to]
// sent as zero or more messages; the cursor advances over batches whose messages are all
// acknowledged, in key order only, so it never passes a row that was not acknowledged.
// No I/O here: pure bookkeeping, unit-tested without a broker.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <optional>
#include <utility>

#include "plumb/storage/outbox.hpp"

namespace plumb::uplink {

using Key = storage::OutboxKey;

struct Span {
  Key from;  // exclusive
  Key to;    // inclusive
};

class StreamTracker {
 public:
  explicit StreamTracker(Key cursor = Key::before_all()) : cursor_(cursor) {}

  // A (re)connection with `head` the newest committed key: what was in flight is forgotten
  // (it is read and sent again from the cursor: QoS 1 duplicates, which the key removes).
  void start(Key head);
  // The span the backlog reads next, at most up to the head of start(); nullopt: caught up.
  [[nodiscard]] std::optional<Span> backlog_span() const;
  // The span the live stream reads next, given the newest committed key; nullopt: nothing new.
  [[nodiscard]] std::optional<Span> live_span(Key head) const;
  // A batch covering `span` went out as `messages` messages (0: nothing in it to send, the
  // cursor may pass it at once). `to` may be short of the span asked for (a read limit).
  // Returns the batch id that acked() takes.
  std::uint64_t sent(Span span, int messages, bool backlog);
  // One message of a batch was acknowledged (PUBACK). Unknown ids (a batch of a previous
  // connection) are ignored.
  void acked(std::uint64_t batch);
  // Rows after the cursor are gone (retention pruned them before they were sent): the cursor
  // and the backlog jump to `to` (docs/uplink.md "Gaps"). Only while nothing is in flight
  // before `to`.
  void skip_to(Key to);

  // A step of the wall clock back (docs/uplink.md "Clock steps"): rows stamped after it sort
  // at or before keys already read, where neither stream looks again. The cursor goes back to
  // `to` (the caller stores it: a restart sends again from there) and is held there: acks no
  // longer move it (completed batches are dropped), skip_to() does nothing, start() keeps the
  // hold. resume() ends it once the clock is past what was read: everything after the cursor
  // goes out again as a backlog (rows sent twice are QoS 1 duplicates, which the key removes).
  void hold_for_step(Key to);
  void resume(Key head);
  [[nodiscard]] bool held() const noexcept { return held_; }

  [[nodiscard]] Key cursor() const noexcept { return cursor_; }
  // True once after the cursor moved.
  bool take_cursor_changed() noexcept { return std::exchange(cursor_changed_, false); }
  [[nodiscard]] std::size_t in_flight() const noexcept { return in_flight_; }
  [[nodiscard]] bool in_backlog() const noexcept { return backlog_; }
  [[nodiscard]] Key backlog_end() const noexcept { return backlog_end_; }
  [[nodiscard]] Key backlog_next() const noexcept { return backlog_next_; }
  [[nodiscard]] std::size_t pending_batches() const noexcept { return pending_.size(); }

 private:
  struct Batch {
    std::uint64_t id = 0;
    Key to;
    int outstanding = 0;
  };
  void advance();

  Key cursor_;
  bool cursor_changed_ = false;
  bool backlog_ = false;
  Key backlog_next_;
  Key backlog_end_;
  Key live_next_;
  bool started_ = false;
  bool held_ = false;
  std::map<Key, Batch> pending_;             // by `from`
  std::map<std::uint64_t, Key> batch_from_;  // id -> from
  std::uint64_t next_batch_ = 1;
  std::size_t in_flight_ = 0;
};

}  // namespace plumb::uplink
