// SPDX-License-Identifier: Apache-2.0
// The writer's commits: a batch of queued items with its rollups, the commands, and the
// rollup flush (docs/storage.md §3; writer.hpp).
#include <spdlog/spdlog.h>

#include <string>
#include <unordered_map>
#include <utility>

#include "plumb/storage/writer.hpp"
#include "writer_db.hpp"

namespace plumb::storage {

SqlStatus Writer::commit_batch(std::size_t& taken, bool flush_rollups) {
  taken = 0;
  Impl& db = *impl_;
  const WalWrite kind = flush_rollups ? WalWrite::batch_with_rollups : WalWrite::batch;
  wal_make_room(db.db.get(), db.wal_hook, kind);
  Transaction tx(db.db);
  if (auto st = tx.begin_immediate(); !st) return st;
  // Rollups (docs/storage.md §3): in-order samples join the pending rollups after COMMIT,
  // written at the next rollup flush; a sample before its sensor's mark (a clock stepped
  // back) is merged into its rows in this transaction, since recovery starts at the mark.
  BucketMap buckets;
  BucketMap late;
  std::unordered_map<std::int64_t, std::int64_t> upto;
  std::unordered_map<std::int64_t, std::int64_t> new_marks;
  std::uint64_t last_seq = 0;
  std::uint64_t dups = 0;
  std::size_t queued_events = 0;
  const bool own = !own_events_.empty();
  std::size_t batch_rolled = 0;
  for (const auto& e : own_events_) {
    if (auto st = db.insert(e); !st) return st;
  }
  for (auto it = pending_.begin(); it != pending_.end() && taken < options_.batch_max_items; ++it) {
    if (std::holds_alternative<std::unique_ptr<Command>>(*it)) break;
    SqlStatus st;
    if (auto* s = std::get_if<SampleItem>(&*it)) {
      const Sample q = quantized(s->sample);
      auto key = db.sensor_key(q.sensor_id);
      if (!key) return unexpected(std::move(key).error());
      auto inserted = db.insert(q, *key);
      if (!inserted) return unexpected(std::move(inserted).error());
      if (*inserted) {
        std::int64_t mark = 0;
        if (const auto m = db.marks.find(*key); m != db.marks.end()) {
          mark = m->second;
        } else {
          mark = new_marks.try_emplace(*key, q.time.utc_ns).first->second;
        }
        const bool in_order = q.time.utc_ns >= mark;
        BucketMap& target = in_order ? buckets : late;
        accumulate(target[{*key, kMinuteS, bucket_start_s(q.time.utc_ns, kMinuteS)}], q);
        accumulate(target[{*key, kHourS, bucket_start_s(q.time.utc_ns, kHourS)}], q);
        if (in_order) {
          auto& u = upto[*key];
          u = std::max(u, q.time.utc_ns + 1);
          ++batch_rolled;
        }
      } else {
        ++dups;
      }
      last_seq = s->seq;
    } else if (auto* t = std::get_if<TowerValue>(&*it)) {
      st = db.insert(*t);
    } else if (auto* ev = std::get_if<Event>(&*it)) {
      st = db.insert(*ev);
      ++queued_events;
    } else if (auto* si = std::get_if<SensorInfo>(&*it)) {
      st = db.insert(*si);
      db.sensor_keys.erase(si->sensor_id);
    } else if (auto* uc = std::get_if<UplinkCursor>(&*it)) {
      st = db.insert(*uc);
    }
    if (!st) return st;
    ++taken;
  }
  for (const auto& [key, acc] : late) {
    if (acc.x.n == 0) continue;
    if (auto st = db.merge_rollup(key, acc); !st) return st;
  }
  if (auto st = db.write_marks(new_marks); !st) return st;
  std::unordered_map<std::int64_t, std::int64_t> flushed_upto;
  if (flush_rollups) {
    if (auto st = db.flush_rollups(&buckets, &upto, flushed_upto); !st) return st;
  }
  // "Atomic Commit In SQLite" / "Write-Ahead Logging": with synchronous=FULL the COMMIT
  // returns only after the WAL frames of this transaction were fsync'ed.
  if (auto st = tx.commit(); !st) return st;
  wal_learn(db.wal_hook, kind);
  db.on_commit();
  for (const auto& [sensor, m] : new_marks) db.marks.emplace(sensor, m);
  if (flush_rollups) {
    db.rollups_flushed(flushed_upto);
    next_rollup_flush_ = clock_->now() + options_.rollup_flush_interval;
  } else {
    for (const auto& [key, acc] : buckets) db.pending_rollups[key].merge(acc);
    for (const auto& [sensor, u] : upto) {
      auto& p = db.pending_upto[sensor];
      p = std::max(p, u);
    }
    db.pending_samples += batch_rolled;
  }
  own_events_.clear();
  if (own || queued_events > 0) forget_stored_events(queued_events, own);
  if (dups > 0) duplicates_.fetch_add(dups);
  batches_.fetch_add(1);
  for (std::size_t i = 0; i < taken; ++i) pending_.pop_front();
  buffered_.fetch_sub(taken);
  if (last_seq != 0) {
    std::function<void(std::uint64_t)> cb;
    {
      std::lock_guard lk(mu_);
      committed_.store(last_seq, std::memory_order_release);
      cb = ack_callback_;
    }
    committed_cv_.notify_all();
    if (cb) cb(last_seq);
  }
  return {};
}

void Writer::run_command(Command& cmd) {
  Impl& db = *impl_;
  SqlStatus result;
  std::unordered_map<std::int64_t, std::int64_t> flushed_upto;
  {
    Transaction tx(db.db);
    result = tx.begin_immediate();
    // Pending rollups first: a re-correction rebuilds rollups from the stored samples.
    if (result) result = db.flush_rollups(nullptr, nullptr, flushed_upto);
    if (result) result = cmd.run(db);
    if (result) result = tx.commit();
  }
  if (result) {
    db.on_commit();
    db.rollups_flushed(flushed_upto);
  }
  if (!result) {
    db.on_rollback();
    (void)db.load_open_sessions();
    if (is_storage_fault(result.error().code)) enter_fault(result.error(), "command");
  }
  if (result && cmd.exports_calibrations && options_.export_calibrations_json) {
    auto json = options_.db_path;
    json += ".calibrations.json";
    if (auto st = db.export_calibrations(json); !st) {
      spdlog::error("storage: {}", st.error().message);
      note_event(EventKind::storage_fault, st.error().message);
    } else if (!st->empty()) {
      spdlog::warn("storage: {}", *st);
      note_event(EventKind::storage_note, *st);
    }
  }
  cmd.answer(std::move(result));
}

void Writer::maybe_flush_rollups(bool stopping) {
  Impl& db = *impl_;
  if (db.pending_rollups.empty()) return;
  if (!stopping && clock_->now() < next_rollup_flush_) return;
  std::unordered_map<std::int64_t, std::int64_t> upto;
  {
    wal_make_room(db.db.get(), db.wal_hook, WalWrite::rollups);
    Transaction tx(db.db);
    if (!tx.begin_immediate()) return;
    if (auto st = db.flush_rollups(nullptr, nullptr, upto); !st) {
      spdlog::warn("storage: rollup flush failed: {}", st.error().message);
      return;
    }
    if (!tx.commit()) return;
    wal_learn(db.wal_hook, WalWrite::rollups);
  }
  db.on_commit();
  db.rollups_flushed(upto);
  next_rollup_flush_ = clock_->now() + options_.rollup_flush_interval;
}

}  // namespace plumb::storage
