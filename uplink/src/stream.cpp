// SPDX-License-Identifier: Apache-2.0
// StreamTracker (stream.hpp): spans to read, batches in flight, the acknowledged cursor.
#include "plumb/uplink/stream.hpp"

#include <algorithm>

namespace plumb::uplink {

void StreamTracker::start(Key head) {
  pending_.clear();
  batch_from_.clear();
  in_flight_ = 0;
  started_ = true;
  backlog_next_ = cursor_;
  backlog_end_ = std::max(head, cursor_);
  backlog_ = backlog_end_ > cursor_;
  live_next_ = backlog_end_;
}

std::optional<Span> StreamTracker::backlog_span() const {
  if (!started_ || !backlog_ || backlog_next_ >= backlog_end_) return std::nullopt;
  return Span{backlog_next_, backlog_end_};
}

std::optional<Span> StreamTracker::live_span(Key head) const {
  if (!started_ || head <= live_next_) return std::nullopt;
  return Span{live_next_, head};
}

std::uint64_t StreamTracker::sent(Span span, int messages, bool backlog) {
  if (backlog) {
    backlog_next_ = std::max(backlog_next_, span.to);
    if (backlog_next_ >= backlog_end_) backlog_ = false;
  } else {
    live_next_ = std::max(live_next_, span.to);
  }
  const std::uint64_t id = next_batch_++;
  if (messages <= 0 && !pending_.empty()) {
    // An empty batch right after the newest one that is complete: extend that one, so that
    // a long backlog does not collect one empty batch per read of the live stream.
    auto last = std::prev(pending_.end());
    if (last->second.to == span.from && last->second.outstanding == 0) {
      last->second.to = span.to;
      advance();
      return id;
    }
  }
  pending_[span.from] = Batch{id, span.to, std::max(0, messages)};
  if (messages > 0) {
    batch_from_[id] = span.from;
    in_flight_ += static_cast<std::size_t>(messages);
  }
  advance();
  return id;
}

void StreamTracker::acked(std::uint64_t batch) {
  const auto f = batch_from_.find(batch);
  if (f == batch_from_.end()) return;
  auto it = pending_.find(f->second);
  if (it == pending_.end() || it->second.id != batch || it->second.outstanding <= 0) return;
  --it->second.outstanding;
  --in_flight_;
  if (it->second.outstanding == 0) batch_from_.erase(f);
  advance();
}

void StreamTracker::skip_to(Key to) {
  if (held_ || to <= cursor_) return;
  // Nothing in flight can lie before `to` (the caller checks); batches after it stay.
  std::erase_if(pending_, [&](const auto& p) { return p.second.to <= to; });
  cursor_ = to;
  cursor_changed_ = true;
  backlog_next_ = std::max(backlog_next_, to);
  if (backlog_next_ >= backlog_end_) backlog_ = false;
  live_next_ = std::max(live_next_, to);
  advance();
}

void StreamTracker::hold_for_step(Key to) {
  held_ = true;
  if (to < cursor_) {
    cursor_ = to;
    cursor_changed_ = true;
  }
  advance();
}

void StreamTracker::resume(Key head) {
  held_ = false;
  start(head);
}

void StreamTracker::advance() {
  if (held_) {
    // The cursor stays; a batch whose messages are all acknowledged is done with.
    std::erase_if(pending_, [](const auto& p) { return p.second.outstanding == 0; });
    return;
  }
  for (auto it = pending_.find(cursor_); it != pending_.end() && it->second.outstanding == 0;
       it = pending_.find(cursor_)) {
    cursor_ = it->second.to;
    cursor_changed_ = true;
    pending_.erase(it);
  }
}

}  // namespace plumb::uplink
