// SPDX-License-Identifier: Apache-2.0
// The writer thread: queue, batching by count or time, acknowledgements and the loop; the
// connection and faults are in writer_open.cpp, commits in writer_commit.cpp, retention and
// the WAL budget in writer_volume.cpp.
#include "plumb/storage/writer.hpp"

#include <spdlog/spdlog.h>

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
    // The power-fail commit asked for did not happen: say so, and ask again next pass.
    const auto power_sync_failed = [&](const char* why) {
      if (power_sync_since == MonoTime{}) return;
      spdlog::error("storage: power failing, and {}: {} items are only in memory", why,
                    buffered_.load());
      std::lock_guard lk(mu_);
      if (power_sync_since_ == MonoTime{}) power_sync_since_ = power_sync_since;
    };
    if (!ensure_open()) {
      power_sync_failed("the database cannot be opened");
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
      power_sync_failed("the commit failed");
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
