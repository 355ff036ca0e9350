// SPDX-License-Identifier: Apache-2.0
// The writer thread: queue, batching by count or time, acknowledgements, faults, retention.
#include "plumb/storage/writer.hpp"

#include <fmt/ranges.h>
#include <spdlog/spdlog.h>
#include <sys/stat.h>
#include <sys/statvfs.h>

#include <algorithm>
#include <fstream>
#include <utility>

#include "writer_db.hpp"

namespace plumb::storage {
namespace {

std::string read_boot_id() {
  std::ifstream f("/proc/sys/kernel/random/boot_id");
  std::string id;
  std::getline(f, id);
  return id.empty() ? std::string("unknown-boot") : id;
}

Event make_event(EventKind kind, std::string detail) {
  Event e;
  e.time = plumb::now();
  e.kind = kind;
  e.detail = std::move(detail);
  return e;
}

}  // namespace

std::unique_ptr<Writer> Writer::start(WriterOptions options) {
  std::unique_ptr<Writer> w(new Writer(std::move(options)));
  w->thread_ = std::thread([p = w.get()] { p->run(); });
  return w;
}

Writer::Writer(WriterOptions options)
    : options_(std::move(options)),
      clock_(options_.clock != nullptr ? options_.clock : &real_clock()) {
  if (options_.boot_id.empty()) options_.boot_id = read_boot_id();
  if (!options_.now_utc_ns) options_.now_utc_ns = [] { return plumb::utc_ns(); };
  max_page_count_.store(options_.max_page_count);
  incoming_.reserve(options_.batch_max_items);
}

Writer::~Writer() { stop(); }

void Writer::stop() {
  {
    std::lock_guard lk(mu_);
    stop_ = true;
  }
  wake_.notify();
  if (thread_.joinable()) thread_.join();
}

bool Writer::push(Item item, bool bounded) noexcept {
  // Commands are not counted against the buffer (callers wait for them); data items are.
  if (bounded && buffered_.load(std::memory_order_relaxed) >= options_.buffer_capacity) {
    overflowed_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  try {
    std::lock_guard lk(mu_);
    if (stop_) return false;
    if (incoming_.empty()) oldest_incoming_ = clock_->now();
    // Events and commands (calibrations, activations, sessions) are durable at once, whatever
    // the durability window (docs/storage.md §3): they commit with everything queued before.
    // So is every item while the power is failing (set_commit_at_once).
    const bool immediate = commit_at_once_ || std::holds_alternative<Event>(item) ||
                           std::holds_alternative<std::unique_ptr<Command>>(item);
    incoming_.push_back(std::move(item));
    buffered_.fetch_add(1, std::memory_order_relaxed);
    if (immediate) flush_ = true;
    const bool wake =
        immediate || incoming_.size() == 1 || incoming_.size() >= options_.batch_max_items;
    if (wake) wake_.notify();
    return true;
  } catch (...) {  // allocation failure: count as overflow rather than throw into the poll loop
    return false;
  }
}

std::uint64_t Writer::enqueue(Sample sample) noexcept {
  if (buffered_.load(std::memory_order_relaxed) >= options_.buffer_capacity) {
    overflowed_.fetch_add(1, std::memory_order_relaxed);
    return 0;
  }
  // Sequence numbers are taken under the queue lock so the queue is in sequence order.
  try {
    std::lock_guard lk(mu_);
    if (stop_) return 0;
    if (incoming_.empty()) oldest_incoming_ = clock_->now();
    const std::uint64_t seq = next_seq_.load(std::memory_order_relaxed) + 1;
    incoming_.push_back(SampleItem{seq, std::move(sample)});
    next_seq_.store(seq, std::memory_order_release);
    buffered_.fetch_add(1, std::memory_order_relaxed);
    if (commit_at_once_) flush_ = true;
    if (commit_at_once_ || incoming_.size() == 1 || incoming_.size() >= options_.batch_max_items)
      wake_.notify();
    return seq;
  } catch (...) {
    overflowed_.fetch_add(1, std::memory_order_relaxed);
    return 0;
  }
}

bool Writer::enqueue(TowerValue value) noexcept { return push(std::move(value), true); }
bool Writer::enqueue(Event event) noexcept {
  // The memo and the queue take events in the same order (unstored_mu_ held over both), so
  // committing the first n queued events removes the first n queued memo entries.
  try {
    std::lock_guard lk(unstored_mu_);
    unstored_.push_back(UnstoredEvent{false, event});
    if (unstored_.size() > kMaxUnstoredEventsShown) {
      if (!unstored_.front().own) ++unstored_queued_dropped_;
      unstored_.pop_front();
    }
    if (push(std::move(event), true)) return true;
    unstored_.pop_back();
    return false;
  } catch (...) {
    return push(std::move(event), true);
  }
}

std::vector<Event> Writer::unstored_events() const {
  std::lock_guard lk(unstored_mu_);
  std::vector<Event> out;
  out.reserve(unstored_.size());
  for (const auto& u : unstored_) out.push_back(u.event);
  return out;
}

void Writer::forget_stored_events(std::size_t queued_committed, bool own_committed) {
  std::lock_guard lk(unstored_mu_);
  const std::size_t skip = std::min(queued_committed, unstored_queued_dropped_);
  unstored_queued_dropped_ -= skip;
  queued_committed -= skip;
  for (auto it = unstored_.begin(); it != unstored_.end();) {
    if (it->own ? own_committed : queued_committed > 0) {
      if (!it->own) --queued_committed;
      it = unstored_.erase(it);
    } else {
      ++it;
    }
  }
}
bool Writer::enqueue(SensorInfo sensor) noexcept { return push(std::move(sensor), true); }
bool Writer::enqueue(UplinkCursor cursor) noexcept { return push(std::move(cursor), true); }

void Writer::set_ack_callback(std::function<void(std::uint64_t)> callback) {
  std::lock_guard lk(mu_);
  ack_callback_ = std::move(callback);
}

bool Writer::wait_committed(std::uint64_t seq, std::chrono::milliseconds timeout) {
  std::unique_lock lk(mu_);
  flush_ = true;
  flush_rollups_ = true;  // a caller that waits reads back what it wrote, rollups included
  wake_.notify();
  return committed_cv_.wait_for(lk, timeout, [&] { return committed_seq() >= seq; });
}

void Writer::flush() noexcept {
  {
    std::lock_guard lk(mu_);
    flush_ = true;
  }
  wake_.notify();
}

void Writer::set_commit_at_once(bool on) noexcept {
  {
    std::lock_guard lk(mu_);
    if (on && !commit_at_once_) power_sync_since_ = clock_->now();
    commit_at_once_ = on;
    if (on) flush_ = true;
  }
  wake_.notify();
}

bool Writer::commit_at_once() const noexcept {
  std::lock_guard lk(mu_);
  return commit_at_once_;
}

WriterStats Writer::stats() const {
  WriterStats s;
  s.accepted = next_seq_.load();
  s.committed = committed_.load();
  s.overflowed = overflowed_.load();
  s.duplicates = duplicates_.load();
  s.batches = batches_.load();
  s.faults = faults_.load();
  s.pruned_rows = pruned_.load();
  s.buffered = buffered_.load();
  s.state = state_.load();
  s.wal_budget_bytes = wal_budget_.load(std::memory_order_relaxed);
  std::lock_guard lk(mu_);
  s.last_error = last_error_;
  return s;
}

// `then` is taken by value like `fn`: it is copied into the command, because push() may
// refuse the command after moving from it and `then` is still called then.
std::future<SqlStatus> Writer::submit(std::function<SqlStatus(Impl&)> fn, bool exports,
                                      // NOLINTNEXTLINE(performance-unnecessary-value-param)
                                      std::function<void(const SqlStatus&)> then) {
  auto cmd = std::make_unique<Command>();
  cmd->run = std::move(fn);
  cmd->exports_calibrations = exports;
  cmd->then = then;  // a copy: push() may refuse the command after moving from it
  auto fut = cmd->done.get_future();
  if (!push(std::move(cmd), false)) {
    const SqlStatus stopped = sql_fail(SQLITE_MISUSE, "writer stopped");
    if (then) then(stopped);
    std::promise<SqlStatus> p;
    p.set_value(stopped);
    return p.get_future();
  }
  flush();
  return fut;
}

void Writer::note_event(EventKind kind, std::string detail) {
  own_events_.push_back(make_event(kind, std::move(detail)));
  try {
    std::lock_guard lk(unstored_mu_);
    unstored_.push_back(UnstoredEvent{true, own_events_.back()});
    if (unstored_.size() > kMaxUnstoredEventsShown) {
      if (!unstored_.front().own) ++unstored_queued_dropped_;
      unstored_.pop_front();
    }
  } catch (...) {  // the memo is for display only
  }
}

bool Writer::ensure_open() {
  if (impl_) {
    const auto want = max_page_count_.load();
    if (want != applied_max_page_count_) {
      const std::string sql =
          "PRAGMA max_page_count=" + std::to_string(want > 0 ? want : 4294967294LL);
      if (impl_->db.exec(sql.c_str())) applied_max_page_count_ = want;
    }
    return true;
  }
  OpenOptions oo;
  oo.vfs = options_.vfs;
  oo.synchronous_full = options_.synchronous_full;
  oo.max_page_count = max_page_count_.load();
  OpenReport report;
  auto db = open_for_writing(options_.db_path, oo, report);
  if (!report.moved_aside.empty()) {
    note_event(EventKind::storage_fault, "corrupt database (" + report.corruption +
                                             ") moved aside to " + report.moved_aside.string() +
                                             "; a new database was started");
    std::lock_guard lk(mu_);
    recovery_ = RecoveryReport{};
    recovery_.moved_aside = report.moved_aside;
    recovery_.corruption = report.corruption;
  }
  if (!db) {
    enter_fault(db.error(), "open");
    return false;
  }
  bool new_boot = false;
  auto impl = Impl::create(std::move(*db), options_.boot_id, new_boot);
  if (!impl) {
    enter_fault(impl.error(), "prepare");
    return false;
  }
  impl_ = std::move(*impl);
  applied_wal_budget_ = 0;  // a new connection: apply the budget again
  applied_max_page_count_ = oo.max_page_count;
  if (new_boot) note_event(EventKind::boot, "boot " + options_.boot_id);
  if (report.migrated_from > 0) {
    note_event(EventKind::storage_note,
               "schema migrated from version " + std::to_string(report.migrated_from));
  }
  if (state_.load() == WriterState::starting) state_.store(WriterState::healthy);
  spdlog::info("storage: writing {}", options_.db_path.string());
  after_open(report);
  // The WAL budget applies from the first commit (SQLite's default lets the WAL grow to
  // 4 MiB, more than a small volume can checkpoint).
  if (impl_) budget_wal();
  return true;
}

// A new database after a corrupt one: its calibrations come back from the export. Then the
// owner learns the active calibrations before anything buffered is committed, and samples
// taken while they were unknown are corrected again (docs/storage.md §6).
void Writer::after_open(const OpenReport& report) {
  if (!report.moved_aside.empty() && report.created) {
    RecoveryReport r;
    r.moved_aside = report.moved_aside;
    r.corruption = report.corruption;
    auto json = options_.db_path;
    json += ".calibrations.json";
    impl_->restore_calibrations(json, r);
    if (!r.restored_from.empty()) {
      std::string detail = fmt::format(
          "after the corrupt database was moved aside, {} calibrations and {} activations were "
          "restored from {}",
          r.calibrations_restored, r.activations_restored, r.restored_from.string());
      if (!r.unrestored_sensors.empty())
        detail +=
            fmt::format("; not restored for sensors {}", fmt::join(r.unrestored_sensors, ", "));
      if (!r.problem.empty()) detail += "; " + r.problem;
      spdlog::warn("storage: {}", detail);
      note_event(EventKind::calibration_change, detail);
    } else {
      const std::string detail =
          "after the corrupt database was moved aside, no calibration could be restored: " +
          r.problem + "; sensors run uncalibrated until calibrations are applied again";
      spdlog::error("storage: {}", detail);
      note_event(EventKind::storage_fault, detail);
    }
    std::lock_guard lk(mu_);
    recovery_ = std::move(r);
  }
  if (!options_.on_open) return;
  auto active = impl_->active_calibrations();
  if (!active) {
    spdlog::error("storage: cannot read the active calibrations: {}", active.error().message);
    return;
  }
  auto fix = options_.on_open(*active);
  if (!fix) return;
  // Everything queued before the owner knew the calibrations is in incoming_ or pending_ now
  // (the owner's hook returned); anything queued later was corrected with them.
  {
    std::lock_guard lk(mu_);
    for (auto& item : incoming_) pending_.push_back(std::move(item));
    incoming_.clear();
  }
  for (auto& item : pending_) {
    if (auto* s = std::get_if<SampleItem>(&item)) fix(s->sample);
  }
}

RecoveryReport Writer::recovery() const {
  std::lock_guard lk(mu_);
  return recovery_;
}

void Writer::enter_fault(const SqlError& error, const char* during) {
  const bool first = state_.load() != WriterState::faulted;
  {
    std::lock_guard lk(mu_);
    last_error_ = error.message;
  }
  if (first) {
    faults_.fetch_add(1);
    fault_since_ = clock_->now();
    state_.store(WriterState::faulted);
    spdlog::error("storage: fault during {}: {} (code {}); buffering in memory", during,
                  error.message, error.code);
    note_event(EventKind::storage_fault, std::string(during) + ": " + error.message +
                                             " (sqlite code " + std::to_string(error.code) + ")");
  }
  const int primary = error.code & 0xff;
  last_error_code_ = primary;
  // Full and busy leave the connection usable; anything else reopens it on the next try,
  // which repeats quick_check and so notices a file that went bad.
  if (primary != SQLITE_FULL && primary != SQLITE_BUSY && primary != SQLITE_LOCKED) impl_.reset();
  // Disk full: the WAL holds many versions of the same hot pages. A checkpoint copies each
  // page once into the database file and TRUNCATE gives the WAL's space back, which often
  // makes room by itself ("Write-Ahead Logging", checkpointing). Failure is harmless.
  if (primary == SQLITE_FULL && impl_) {
    (void)impl_->db.exec("PRAGMA wal_checkpoint(TRUNCATE)");
    impl_->wal_hook.last_frames = 0;  // or still there: then counted as the next commit's
  }
  // A full volume (not a max_page_count bound: budget_wal looks at the volume itself): the
  // batch is rolled back and kept; make room now so that the retry can succeed.
  if (primary == SQLITE_FULL && impl_) {
    budget_wal();
    if (volume_prune_rows_ > 0) maybe_prune(true);
  }
}

void Writer::leave_fault() {
  const auto secs = std::chrono::duration<double>(clock_->now() - fault_since_).count();
  spdlog::warn("storage: writing resumed after {:.1f} s", secs);
  note_event(EventKind::storage_resumed, fmt::format("writing resumed after {:.1f} s; {} samples "
                                                     "overflowed so far",
                                                     secs, overflowed_.load()));
}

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

void Writer::maybe_prune(bool force) {
  const auto now = clock_->now();
  // Short of space on the volume: prune at once, not at the next retention interval (the
  // feed of one interval may be more than the reserve holds).
  const std::int64_t volume_rows = volume_prune_rows_;
  if (!force && volume_rows == 0 && now < next_prune_) return;
  next_prune_ = now + options_.retention.prune_interval;
  Impl& db = *impl_;
  // A delete dirties every leaf it empties, so a large step would write the WAL past its
  // budget: the rows for the volume go in steps of at most an eighth of the WAL budget,
  // each followed by a checkpoint, so that the WAL restarts small and the freed leaves are
  // on the file's free list for the next commits to reuse.
  const std::int64_t bps = std::max<std::int64_t>(16, bytes_per_sample_);
  const std::int64_t step_rows = applied_wal_budget_ > 0
                                     ? std::max<std::int64_t>(64, applied_wal_budget_ / 8 / bps)
                                     : std::int64_t{options_.retention.prune_rows_per_step};
  std::int64_t left = volume_rows;
  bool first = true;
  while (first || left > 0) {
    const std::int64_t rows = std::min(left, step_rows);
    if (rows > 0) {
      wal_checkpoint_passive(db.db.get(), db.wal_hook);
    } else {
      wal_make_room(db.db.get(), db.wal_hook, WalWrite::prune);
    }
    Transaction tx(db.db);
    if (!tx.begin_immediate()) return;
    // The time-based retention once per call; the volume's rows in steps.
    RetentionOptions r = options_.retention;
    if (!first) r.raw_keep_s = r.minute_keep_s = r.hour_keep_s = r.events_keep_s = 0;
    auto n = db.prune_step(r, options_.now_utc_ns(), rows);
    if (!n) {
      spdlog::warn("storage: retention step failed: {}", n.error().message);
      return;
    }
    if (!tx.commit()) return;
    if (rows == 0) wal_learn(db.wal_hook, WalWrite::prune);
    pruned_.fetch_add(static_cast<std::uint64_t>(*n));
    first = false;
    left -= rows;
    if (rows > 0 && *n == 0) break;  // nothing left to prune but the newest samples
  }
  if (volume_rows > 0) {
    volume_prune_rows_ = 0;  // budget_wal measures again after the next pass
    // Moving pages (incremental_vacuum) would only write the WAL again.
    wal_checkpoint_passive(db.db.get(), db.wal_hook);
    return;
  }
  // Give free pages back to the file system a few at a time (auto_vacuum=INCREMENTAL). A
  // page moved writes itself, its parent and the pointer map to the WAL: at most a quarter
  // of the WAL budget's pages are moved per step, and the WAL makes room for the step first.
  std::int64_t vac_pages = options_.retention.vacuum_pages_per_step;
  if (applied_wal_budget_ > 0) {
    vac_pages = std::clamp<std::int64_t>(applied_wal_budget_ / 4 / 4096, 4, vac_pages);
  }
  const std::string vac = "PRAGMA incremental_vacuum(" + std::to_string(vac_pages) + ")";
  wal_make_room(db.db.get(), db.wal_hook, WalWrite::vacuum);
  if (db.db.exec(vac.c_str())) wal_learn(db.wal_hook, WalWrite::vacuum);
}

// WAL budget (docs/storage.md §4, issue 17 item 1). A checkpoint copies the WAL's pages into
// the database file, which may have to grow by up to the WAL's size, so the WAL must never
// hold more than the volume can still absorb: the budget is 1/16 of the volume (64 KiB to
// 4 MiB). SQLite checkpoints when the WAL reaches wal_autocheckpoint pages ("Write-Ahead
// Logging", automatic checkpoint) and truncates the file back to journal_size_limit after
// it restarts ("PRAGMA journal_size_limit"). Space for new rows is what the volume has free
// plus the file's free pages, less the WAL at its budget and the checkpoint's headroom (the
// budget again); when it would fall below the reserve within the next pass (the buffered
// samples plus a batch, twice: in the WAL, then in the file), enough of the oldest raw
// samples are pruned at once to make up the deficit and one more pass.
void Writer::budget_wal() {
  constexpr std::int64_t kWalMinBytes = 64 * 1024;
  constexpr std::int64_t kWalMaxBytes = 4 * 1024 * 1024;  // SQLite's default: 1000 4-KiB pages
  constexpr std::int64_t kGuessBytesPerSample = 64;       // until measured (§2 representation)
  Impl& db = *impl_;
  auto wal = options_.db_path;
  wal += "-wal";
  struct stat wst {};
  const std::int64_t wal_bytes = ::stat(wal.c_str(), &wst) == 0 ? wst.st_size : 0;
  const auto dir = options_.db_path.has_parent_path() ? options_.db_path.parent_path()
                                                      : std::filesystem::path(".");
  struct statvfs vfs {};
  if (::statvfs(dir.c_str(), &vfs) != 0) return;
  const auto avail =
      static_cast<std::int64_t>(vfs.f_bavail) * static_cast<std::int64_t>(vfs.f_frsize);
  const auto volume =
      static_cast<std::int64_t>(vfs.f_blocks) * static_cast<std::int64_t>(vfs.f_frsize);
  const auto page_q = db.db.query_int("PRAGMA page_size");
  const std::int64_t page = page_q && *page_q > 0 ? *page_q : 4096;
  // A fixed share of the volume, not of what is free now: a WAL file that grew while the
  // volume was empty could not be checkpointed once the database has filled the rest.
  std::int64_t budget = std::clamp(volume / 16, kWalMinBytes, kWalMaxBytes);
  if (options_.retention.max_db_bytes > 0) {
    budget = std::max(kWalMinBytes, std::min(budget, options_.retention.max_db_bytes / 8));
  }
  if (budget != applied_wal_budget_) {
    // In place of wal_autocheckpoint (which checkpoints only after the commit that reached
    // it, so the WAL may exceed it by a whole commit): a hook that checkpoints when the next
    // commit would exceed the budget ("sqlite3_wal_hook"), and a check before each write
    // that can be larger than a batch (wal_budget.hpp).
    install_wal_budget_hook(db.db.get(), db.wal_hook,
                            static_cast<int>(std::max<std::int64_t>(8, budget / page)));
    const std::string sql = "PRAGMA journal_size_limit=" + std::to_string(budget);
    if (db.db.exec(sql.c_str())) {
      applied_wal_budget_ = budget;
      wal_budget_.store(budget, std::memory_order_relaxed);
    }
  }
  // A WAL already past the budget (the budget shrank, or readers held an old snapshot):
  // checkpoint now and give the space back.
  if (wal_bytes > budget) {
    (void)db.db.exec("PRAGMA wal_checkpoint(TRUNCATE)");
    db.wal_hook.last_frames = 0;
  }
  const std::int64_t reserve = options_.retention.volume_reserve_bytes < 0
                                   ? volume / 10
                                   : options_.retention.volume_reserve_bytes;
  volume_prune_rows_ = 0;
  if (reserve <= 0) return;
  const auto free_pages = db.db.query_int("PRAGMA freelist_count");
  const std::int64_t spare = avail + (free_pages ? *free_pages : 0) * page + wal_bytes - 2 * budget;
  const auto growth_rows = static_cast<std::int64_t>(buffered_.load() + options_.batch_max_items);
  auto deficit = [&](std::int64_t bytes_per_sample) {
    return reserve + 2 * growth_rows * bytes_per_sample - spare;
  };
  const std::int64_t guess = bytes_per_sample_ > 0 ? bytes_per_sample_ : kGuessBytesPerSample;
  // Near the reserve: measure what a stored sample costs (used pages per raw row), at most
  // once a minute (count(*) reads the whole table; the cost per row hardly changes).
  const auto now = clock_->now();
  if (deficit(2 * guess) > -reserve && (bytes_per_sample_ == 0 || now >= next_sample_measure_)) {
    next_sample_measure_ = now + std::chrono::minutes(1);
    const auto pages = db.db.query_int("PRAGMA page_count");
    const auto rows = db.db.query_int("SELECT count(*) FROM samples");
    if (pages && free_pages && rows && *rows > 0) {
      bytes_per_sample_ = std::max<std::int64_t>(16, (*pages - *free_pages) * page / *rows);
    }
  }
  const std::int64_t bps = bytes_per_sample_ > 0 ? bytes_per_sample_ : kGuessBytesPerSample;
  const std::int64_t short_bytes = deficit(bps);
  if (short_bytes > 0) {
    // The step scales with the deficit, and takes one pass more, so that it does not run on
    // every pass.
    volume_prune_rows_ = short_bytes / bps + 1 + growth_rows;
    if (now >= next_volume_warning_) {
      next_volume_warning_ = now + std::chrono::minutes(10);
      spdlog::warn(
          "storage: {} KiB free on the volume beyond the WAL budget and its checkpoint, "
          "{} KiB short of the reserve and the next pass: pruning the oldest raw samples",
          spare / 1024, short_bytes / 1024);
    }
  }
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

void Writer::wait_locked(std::unique_lock<std::mutex>& lk, MonoTime until,
                         const std::function<bool()>& pred) {
  // The Wakeup remembers a notification given between the check and the wait, so none is
  // lost; a stale one only makes the loop check once more.
  while (!pred()) {
    if (clock_->now() >= until) return;
    lk.unlock();
    (void)clock_->wait_until(until, wake_);
    lk.lock();
  }
}

void Writer::wait_retry() {
  const auto delay = backoff_.next();
  if (options_.on_retry_wait) options_.on_retry_wait(delay);
  const auto until = clock_->now() + delay;
  std::unique_lock lk(mu_);
  wait_locked(lk, until, [&] { return stop_; });
}

void Writer::run() {
  next_prune_ = clock_->now() + options_.retention.prune_interval;
  next_rollup_flush_ = clock_->now() + options_.rollup_flush_interval;
  bool stopping = false;
  bool first_pass = true;  // opens the database at once, not after the first idle wait
  while (true) {
    bool rollups_now = false;
    MonoTime power_sync_since{};  // a power-fail commit asked for at this time
    {
      std::unique_lock lk(mu_);
      const auto have_work = [&] {
        return stop_ || flush_ || incoming_.size() >= options_.batch_max_items;
      };
      if (incoming_.empty() && pending_.empty() && !first_pass) {
        wait_locked(lk, clock_->now() + options_.retention.prune_interval,
                    [&] { return stop_ || flush_ || !incoming_.empty(); });
      }
      if (!incoming_.empty() && !have_work()) {
        wait_locked(lk, oldest_incoming_ + options_.batch_max_delay, have_work);
      }
      for (auto& item : incoming_) pending_.push_back(std::move(item));
      incoming_.clear();
      stopping = stop_;
      flush_ = false;
      rollups_now = flush_rollups_;
      flush_rollups_ = false;
      power_sync_since = std::exchange(power_sync_since_, MonoTime{});
    }
    first_pass = false;
    if (!ensure_open()) {
      if (power_sync_since != MonoTime{}) {
        spdlog::error(
            "storage: power failing, and the database cannot be opened: {} items are "
            "only in memory",
            buffered_.load());
        std::lock_guard lk(mu_);
        if (power_sync_since_ == MonoTime{}) power_sync_since_ = power_sync_since;
      }
      if (stopping) break;
      wait_retry();
      continue;
    }
    bool failed = false;
    // While faulted, own_events_ holds the fault event, so this loop runs and retries.
    while (!pending_.empty() || !own_events_.empty()) {
      auto* cmd =
          pending_.empty() ? nullptr : std::get_if<std::unique_ptr<Command>>(&pending_.front());
      std::size_t taken = 0;
      if (cmd != nullptr && own_events_.empty()) {
        run_command(**cmd);
        pending_.pop_front();
        buffered_.fetch_sub(1);
        if (!impl_) {
          failed = true;
          break;
        }
        continue;
      }
      // flush() / events commit at once but leave the rollups pending: they are recomputed
      // from the committed samples after a crash (docs/storage.md §3 "Rollups").
      const bool flush_rollups = stopping || rollups_now || clock_->now() >= next_rollup_flush_ ||
                                 impl_->pending_samples >= options_.rollup_flush_samples;
      if (auto st = commit_batch(taken, flush_rollups); !st) {
        if (impl_) impl_->on_rollback();
        enter_fault(st.error(), "commit");
        failed = true;
        break;
      }
      if (state_.load() == WriterState::faulted) {
        leave_fault();  // queues the "resumed" event, written by the next pass
        state_.store(WriterState::healthy);
      }
      backoff_.reset();
    }
    if (failed) {
      if (power_sync_since != MonoTime{}) {
        spdlog::error(
            "storage: power failing, and the commit failed: {} items are only in "
            "memory",
            buffered_.load());
        std::lock_guard lk(mu_);
        if (power_sync_since_ == MonoTime{}) power_sync_since_ = power_sync_since;
      }
    } else if (power_sync_since != MonoTime{}) {
      spdlog::warn(
          "storage: power failing: everything accepted (up to sample {}) is committed "
          "and synced, {:.1f} ms after the signal",
          committed_seq(), static_cast<double>((clock_->now() - power_sync_since).count()) * 1e-6);
    }
    if (failed) {
      if (stopping) break;
      wait_retry();
      continue;
    }
    if (impl_) maybe_flush_rollups(stopping || rollups_now);
    if (impl_) budget_wal();
    if (impl_) maybe_prune();
    if (stopping) break;
  }
  impl_.reset();
  state_.store(WriterState::stopped);
  // Commands never run get an answer, so no caller waits forever.
  for (auto& item : pending_) {
    if (auto* cmd = std::get_if<std::unique_ptr<Command>>(&item)) {
      (*cmd)->answer(sql_fail(SQLITE_ABORT, "writer stopped before the command ran"));
    }
  }
  {
    std::lock_guard lk(mu_);
    for (auto& item : incoming_) {
      if (auto* cmd = std::get_if<std::unique_ptr<Command>>(&item)) {
        (*cmd)->answer(sql_fail(SQLITE_ABORT, "writer stopped before the command ran"));
      }
    }
  }
  committed_cv_.notify_all();
}

}  // namespace plumb::storage
