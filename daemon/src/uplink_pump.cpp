// SPDX-License-Identifier: Apache-2.0
// The uplink's streams (uplink_service.hpp; docs/uplink.md "Store-and-forward"): samples (or
// their minute rollups), tower values and events, read from the database after each
// stream's cursor and published; backlog at the capped rate, live data as it commits.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <map>
#include <nlohmann/json.hpp>

#include "plumb/storage/outbox.hpp"
#include "plumb/time.hpp"
#include "uplink_service.hpp"

namespace plumb::daemon {
namespace {

using uplink::Key;
constexpr std::int64_t kMinuteNs = 60 * kNsPerS;
constexpr const char* kStreamNames[] = {"samples", "tower", "events"};
// Rows one read of the rollup stream takes at most (about 20 min of 8 sensors at 1 Hz): the
// minutes it covers go out as one message per sensor.
constexpr std::int64_t kRollupReadRows = 10'000;
// How often the backlog is counted for the status (a bounded COUNT over the key range).
constexpr std::int64_t kBacklogCountPeriodNs = 5 * kNsPerS;
constexpr std::int64_t kBacklogCountLimit = 10'000'000;

std::int64_t floor_to(std::int64_t v, std::int64_t step) {
  std::int64_t q = v / step;
  if (q * step > v) --q;
  return q * step;
}

}  // namespace

void UplinkService::load_cursors() {
  auto r = storage::Reader::open(db_path_);
  if (!r) {
    spdlog::warn("uplink {}: cursors not readable yet ({}); starting from the oldest rows",
                 cfg_.name, r.error().message);
    return;
  }
  for (std::size_t i = 0; i < kStreams; ++i) {
    auto c = storage::uplink_cursor(*r, cfg_.name, kStreamNames[i]);
    if (c && *c) {
      trackers_[i] = uplink::StreamTracker(Key{(*c)->key_utc_ns, (*c)->key_sub});
      spdlog::info("uplink {}: {} acknowledged up to {} ({})", cfg_.name, kStreamNames[i],
                   i == kEvents ? fmt::format("event {}", (*c)->key_utc_ns)
                                : storage::format_utc_ns((*c)->key_utc_ns),
                   (*c)->key_sub);
    }
  }
  hold_if_clock_behind_store(*r);
}

std::optional<Key> UplinkService::samples_head(storage::Reader& r) {
  auto newest = storage::newest_sample_key(r);
  if (!newest || !*newest) return std::nullopt;
  // Rows stamped within settle_ms of the newest may still be committed behind it (the bus
  // threads' readings reach the writer in drain order, not stamp order): not read yet.
  const std::int64_t t = (*newest)->utc_ns - cfg_.settle_ms * kNsPerMs;
  if (cfg_.per_sample) return Key::end_of(t);
  return Key::end_of(floor_to(t, kMinuteNs) - 1);  // complete minutes only
}

std::optional<Key> UplinkService::tower_head(storage::Reader& r) {
  auto newest = storage::newest_tower_key(r, tower_id_);
  if (!newest || !*newest) return std::nullopt;
  return Key::end_of((*newest)->utc_ns - cfg_.settle_ms * kNsPerMs);
}

std::optional<Key> UplinkService::events_head(storage::Reader& r) {
  auto newest = storage::newest_event_id(r);
  if (!newest || !*newest) return std::nullopt;
  return Key{**newest, 0};
}

void UplinkService::start_streams(storage::Reader& r) {
  const std::optional<Key> heads[] = {samples_head(r), tower_head(r), events_head(r)};
  for (std::size_t i = 0; i < kStreams; ++i) {
    trackers_[i].start(heads[i].value_or(trackers_[i].cursor()));
    if (trackers_[i].in_backlog()) {
      spdlog::info("uplink {}: {} backlog to send (oldest first, at most {} messages/s)", cfg_.name,
                   kStreamNames[i], cfg_.backlog_rate_msgs_per_s);
    }
  }
  count_backlog(r);
}

std::size_t UplinkService::free_window() const {
  const auto window = static_cast<std::size_t>(cfg_.max_inflight);
  return in_flight_.size() >= window ? 0 : window - in_flight_.size();
}

bool UplinkService::send(std::size_t stream, uplink::Span span,
                         const std::vector<Message>& messages, bool backlog) {
  // The window (max_inflight): a batch waits while it does not fit, unless nothing is in
  // flight (one batch is at most one message per sensor, docs/uplink.md "Memory").
  if (!messages.empty() && messages.size() > free_window() && !in_flight_.empty()) return false;
  const std::uint64_t batch =
      trackers_[stream].sent(span, static_cast<int>(messages.size()), backlog);
  if (backlog) backlog_rate_.take(static_cast<int>(messages.size()));
  const std::int64_t now = monotonic_ns();
  for (auto& m : messages) {
    auto mid = session_->publish(m.topic, m.payload, m.retain);
    if (!mid) {
      disconnect_rc_ = -1;
      error_ = mid.error().message;
      return false;
    }
    in_flight_[*mid] = InFlight{stream, batch, now};
    ++status_.sent;
  }
  return true;
}

void UplinkService::check_gap(storage::Reader& r) {
  // Retention deletes the oldest rows first: when the oldest stored sample is newer than the
  // cursor, the rows between were pruned before they were sent (docs/uplink.md "Gaps").
  auto& t = trackers_[kSamples];
  if (!t.in_backlog() || t.cursor() == Key::before_all() || t.cursor() != t.backlog_next()) return;
  auto oldest = storage::oldest_sample_key(r);
  if (!oldest || !*oldest || **oldest <= t.cursor()) return;
  const Key before{(*oldest)->utc_ns, (*oldest)->sub - 1};
  if (before <= t.cursor()) return;
  const nlohmann::json detail = {{"uplink", cfg_.name},
                                 {"stream", "samples"},
                                 {"after_utc_ns", t.cursor().utc_ns},
                                 {"before_utc_ns", (*oldest)->utc_ns},
                                 {"reason", "pruned by retention before it was sent"}};
  spdlog::warn(
      "uplink {}: samples stamped after {} and before {} were pruned before they could "
      "be sent: gap event",
      cfg_.name, storage::format_utc_ns(t.cursor().utc_ns),
      storage::format_utc_ns((*oldest)->utc_ns));
  hooks_.event({plumb::now(), storage::EventKind::gap, "", detail.dump()});
  t.skip_to(before);
}

bool UplinkService::pump_samples(storage::Reader& r, bool backlog) {
  auto& t = trackers_[kSamples];
  std::optional<uplink::Span> span;
  if (backlog) {
    check_gap(r);
    span = t.backlog_span();
  } else if (auto head = samples_head(r)) {
    span = t.live_span(*head);
    if (span && span->from != Key::before_all() &&
        span->to.utc_ns - span->from.utc_ns < cfg_.publish_interval_s * kNsPerS) {
      return false;  // the next batch is not due yet
    }
  }
  if (!span) return false;
  const std::int64_t limit = cfg_.per_sample ? cfg_.batch_max_records : kRollupReadRows;
  auto rows = storage::samples_after(r, span->from, span->to, limit);
  if (!rows) {
    spdlog::warn("uplink {}: {}", cfg_.name, rows.error().message);
    return false;
  }
  if (static_cast<std::int64_t>(rows->size()) == limit) {
    // Cut at the read limit: per sample after the last row; for rollups before its minute.
    span->to = rows->back().key;
    if (!cfg_.per_sample) {
      const std::int64_t cut = floor_to(rows->back().key.utc_ns, kMinuteNs);
      if (Key::end_of(cut - 1) > span->from) {
        span->to = Key::end_of(cut - 1);
        std::erase_if(*rows, [&](const auto& k) { return k.key.utc_ns >= cut; });
      }
    }
  }
  std::vector<Message> messages;
  const auto per_message = static_cast<std::size_t>(cfg_.batch_max_records);
  if (cfg_.per_sample) {
    std::map<std::string, std::vector<const storage::StoredSample*>> by_sensor;
    for (const auto& k : *rows) by_sensor[k.stored.sample.sensor_id].push_back(&k.stored);
    for (const auto& [sensor, list] : by_sensor) {
      for (std::size_t i = 0; i < list.size(); i += per_message) {
        const std::vector<const storage::StoredSample*> part(
            list.begin() + static_cast<std::ptrdiff_t>(i),
            list.begin() + static_cast<std::ptrdiff_t>(std::min(list.size(), i + per_message)));
        messages.push_back(
            {topics_.samples(sensor), uplink::samples_payload(tower_id_, sensor, part)});
      }
    }
  } else {
    const auto rollups = uplink::minute_rollups(*rows);
    std::map<std::string, std::vector<const uplink::MinuteRollup*>> by_sensor;
    for (const auto& m : rollups) by_sensor[m.sensor_id].push_back(&m);
    for (const auto& [sensor, list] : by_sensor) {
      for (std::size_t i = 0; i < list.size(); i += per_message) {
        const std::vector<const uplink::MinuteRollup*> part(
            list.begin() + static_cast<std::ptrdiff_t>(i),
            list.begin() + static_cast<std::ptrdiff_t>(std::min(list.size(), i + per_message)));
        messages.push_back({topics_.samples(sensor),
                            uplink::rollups_payload(tower_id_, sensor, part, cfg_.rollup_std)});
      }
    }
  }
  return send(kSamples, *span, messages, backlog);
}

bool UplinkService::pump_tower(storage::Reader& r, bool backlog) {
  auto& t = trackers_[kTower];
  std::optional<uplink::Span> span;
  if (backlog) {
    span = t.backlog_span();
  } else if (auto head = tower_head(r)) {
    span = t.live_span(*head);
    if (span && span->from != Key::before_all() &&
        span->to.utc_ns - span->from.utc_ns < cfg_.publish_interval_s * kNsPerS) {
      return false;
    }
  }
  if (!span) return false;
  auto rows =
      storage::tower_values_after(r, tower_id_, span->from, span->to, cfg_.batch_max_records);
  if (!rows) return false;
  if (static_cast<std::int64_t>(rows->size()) == cfg_.batch_max_records)
    span->to = rows->back().key;
  // One stored instant per tower_period_s (the byte budget, docs/uplink.md "Backhaul"): the
  // first of each period; the cursor passes the others.
  std::vector<storage::TowerValue> keep;
  const std::int64_t period_ns = cfg_.tower_period_s * kNsPerS;
  for (const auto& k : *rows) {
    const std::int64_t bucket = floor_to(k.value.utc_ns, period_ns);
    if (k.value.utc_ns != last_tower_instant_ && bucket == last_tower_bucket_) continue;
    last_tower_bucket_ = bucket;
    last_tower_instant_ = k.value.utc_ns;
    keep.push_back(k.value);
  }
  std::vector<Message> messages;
  if (!keep.empty())
    messages.push_back({topics_.tower(), uplink::tower_payload(tower_id_, tower_base_, keep)});
  return send(kTower, *span, messages, backlog);
}

bool UplinkService::pump_events(storage::Reader& r, bool backlog) {
  auto& t = trackers_[kEvents];
  std::optional<uplink::Span> span;
  if (backlog) {
    span = t.backlog_span();
  } else if (auto head = events_head(r)) {
    span = t.live_span(*head);
  }
  if (!span || free_window() < 2) return false;
  const std::int64_t limit =
      std::min<std::int64_t>(cfg_.batch_max_records, static_cast<std::int64_t>(free_window()) - 1);
  auto rows = storage::events_after(
      r, span->from.utc_ns == Key::before_all().utc_ns ? 0 : span->from.utc_ns, span->to.utc_ns,
      limit);
  if (!rows || rows->empty()) return false;
  span->to = Key{rows->back().id, 0};
  std::vector<Message> messages;
  std::vector<const storage::KeyedEvent*> list;
  for (const auto& e : *rows) {
    list.push_back(&e);
    if (!uplink::is_alarm_kind(e.kind)) continue;
    if (auto a = uplink::alarm_message(tower_id_, e)) {
      messages.push_back({topics_.alarm(a->id), std::move(a->payload), true});
    } else {
      spdlog::debug(
          "uplink {}: event {} ({}): detail is not a JSON object with an id; not "
          "published on alarm/<id>",
          cfg_.name, e.id, e.kind);
    }
  }
  messages.insert(messages.begin(),
                  Message{topics_.event(), uplink::events_payload(tower_id_, list)});
  return send(kEvents, *span, messages, backlog);
}

void UplinkService::pump() {
  if (state_ != State::connected || !session_) return;
  auto r = storage::Reader::open(db_path_);
  if (!r) {
    spdlog::warn("uplink {}: database not readable: {}", cfg_.name, r.error().message);
    return;
  }
  // Live data first (new data keeps flowing during a backlog), then the backlog while the
  // rate cap has tokens; every read is bounded, and a pass ends when the window is full.
  for (int pass = 0; pass < 64 && free_window() > 0 && state_ == State::connected; ++pass) {
    bool any = false;
    any |= pump_events(*r, false);
    any |= pump_samples(*r, false);
    any |= pump_tower(*r, false);
    if (backlog_rate_.available(mono_now()) > 0) {
      any |= pump_events(*r, true);
      if (backlog_rate_.available(mono_now()) > 0) any |= pump_samples(*r, true);
      if (backlog_rate_.available(mono_now()) > 0) any |= pump_tower(*r, true);
    }
    if (!any || disconnect_rc_) break;
  }
  save_cursors(false);
  count_backlog(*r);
  handle_callbacks();
}

void UplinkService::count_backlog(storage::Reader& r) {
  const std::int64_t now = monotonic_ns();
  if (last_backlog_count_mono_ns_ != 0 && now - last_backlog_count_mono_ns_ < kBacklogCountPeriodNs)
    return;
  last_backlog_count_mono_ns_ = now;
  auto st = r.db().prepare(
      "SELECT COUNT(*) FROM (SELECT 1 FROM samples WHERE (utc_ns, sensor) > (?1, ?2) LIMIT ?3)",
      false);
  if (!st) return;
  st->bind(1, trackers_[kSamples].cursor().utc_ns);
  st->bind(2, trackers_[kSamples].cursor().sub);
  st->bind(3, kBacklogCountLimit);
  if (st->step() == SQLITE_ROW) status_.backlog_samples = st->col_int(0);
}

void UplinkService::save_cursors(bool force) {
  const std::int64_t now = monotonic_ns();
  if (!force && now - last_cursor_save_mono_ns_ < kNsPerS) return;
  last_cursor_save_mono_ns_ = now;
  for (std::size_t i = 0; i < kStreams; ++i) {
    if (!trackers_[i].take_cursor_changed() && !force) continue;
    const Key c = trackers_[i].cursor();
    if (c == Key::before_all()) continue;
    hooks_.cursor({cfg_.name, kStreamNames[i], c.utc_ns, c.sub, utc_ns()});
  }
}

}  // namespace plumb::daemon
