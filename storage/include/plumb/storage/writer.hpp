// SPDX-License-Identifier: Apache-2.0
// The single writer thread: bounded non-blocking enqueue, batched commits, acknowledgements,
// rollups, retention and fault handling (disk full, read-only, locked, corrupt).
#pragma once

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <filesystem>
#include <functional>
#include <future>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <variant>
#include <vector>

#include "plumb/clock.hpp"
#include "plumb/storage/schema.hpp"
#include "plumb/storage/sqlite.hpp"
#include "plumb/storage/types.hpp"

namespace plumb::storage {

struct RetentionOptions {
  std::int64_t raw_keep_s = 180LL * 86400;         // raw samples
  std::int64_t minute_keep_s = 3LL * 365 * 86400;  // minute rollups
  std::int64_t hour_keep_s = 0;                    // hour rollups; 0 = forever
  std::int64_t events_keep_s = 0;                  // 0 = forever
  std::int64_t max_db_bytes = 0;                   // 0 = no bound; else oldest raw samples go first
  int prune_rows_per_step = 2000;                  // rows deleted per step (one short transaction)
  std::chrono::milliseconds prune_interval{2000};
  int vacuum_pages_per_step = 256;  // PRAGMA incremental_vacuum(N) per step
  // Free space kept on the volume (docs/storage.md §4 "WAL budget"): below it the oldest raw
  // samples are pruned, before the volume is full. -1 = automatic (1/10 of the volume, kept
  // beyond the WAL budget and the checkpoint's headroom), 0 = off.
  std::int64_t volume_reserve_bytes = -1;
};

struct WriterOptions {
  std::filesystem::path db_path;
  std::size_t batch_max_items = 2000;              // commit when this many are queued ...
  std::chrono::milliseconds batch_max_delay{200};  // ... or the oldest waited this long
  // (the durability window, docs/storage.md §3; events and commands commit at once)
  // Rollups are written once per this interval (or this many samples), not per batch: the
  // open buckets are kept in memory and recomputed from the samples after a crash.
  std::chrono::milliseconds rollup_flush_interval{600'000};
  std::size_t rollup_flush_samples = 100'000;
  std::size_t buffer_capacity = 200'000;           // items held in memory (queue + fault buffer)
  std::chrono::milliseconds retry_interval{1000};  // after a storage fault
  RetentionOptions retention;
  std::string vfs;                  // empty = default VFS (tests register a shim)
  bool synchronous_full = true;     // see docs/storage.md; false only in the shim's control test
  std::int64_t max_page_count = 0;  // PRAGMA max_page_count; 0 = unbounded
  std::string boot_id;              // empty = /proc/sys/kernel/random/boot_id
  bool export_calibrations_json = true;      // "<db>.calibrations.json" after each change
  std::function<std::int64_t()> now_utc_ns;  // retention clock; empty = CLOCK_REALTIME
  // Bounded exponential back-off between retries after a storage fault: retry_interval,
  // then twice as long each time up to retry_interval_max (docs/storage.md §4).
  std::chrono::milliseconds retry_interval_max{8000};
  // Test seam: told each back-off delay before the writer waits it out (virtual-time tests).
  std::function<void(std::chrono::milliseconds)> on_retry_wait;
  // Time and wake-ups of the writer thread (plumb/clock.hpp): the durability window, the
  // rollup flush and retention intervals and the fault back-off are measured and waited on
  // this clock. Null: the real clock. A VirtualClock lets tests run the window in virtual time.
  Clock* clock = nullptr;
  // Runs on the writer thread each time the database has been opened (at start, again after
  // a fault, late), before anything buffered is committed, with the active calibration of
  // every sensor that has one. It may return a function that the writer then applies to every
  // sample not yet committed, so that samples taken while the calibrations were unknown are
  // not stored uncalibrated (docs/storage.md §6). Keep it short; it must not wait on the
  // writer.
  std::function<std::function<void(Sample&)>(const std::vector<Calibration>& active)> on_open;
};

// Bounded exponential back-off (docs/storage.md §4): next() returns initial, 2 x initial,
// 4 x initial, ... capped at max; reset() after a success. Pure, so its schedule is tested
// without waiting.
class RetryBackoff {
 public:
  RetryBackoff(std::chrono::milliseconds initial, std::chrono::milliseconds max) noexcept
      : initial_(initial), max_(std::max(initial, max)), next_(initial) {}
  std::chrono::milliseconds next() noexcept {
    const auto d = next_;
    next_ = std::min(max_, next_ * 2);
    return d;
  }
  void reset() noexcept { next_ = initial_; }

 private:
  std::chrono::milliseconds initial_, max_, next_;
};

// What the writer did after finding the database corrupt and starting a new one (at most
// once per Writer): the file moved aside and what came back from the calibration export.
struct RecoveryReport {
  std::filesystem::path moved_aside;    // empty: no recovery in this writer's life
  std::string corruption;               // quick_check's complaint
  std::filesystem::path restored_from;  // the export used; empty: none was usable
  std::int64_t calibrations_restored = 0;
  std::int64_t activations_restored = 0;
  // Sensors of the export whose calibrations or activations could not all be restored.
  std::vector<std::string> unrestored_sensors;
  std::string problem;  // why the export (or part of it) could not be used; empty: none
};

enum class WriterState : std::uint8_t { starting, healthy, faulted, stopped };

struct WriterStats {
  std::uint64_t accepted = 0;    // samples accepted by enqueue (= last sequence number)
  std::uint64_t committed = 0;   // highest acknowledged sequence number
  std::uint64_t overflowed = 0;  // items (samples, events, ...) refused: buffer full
  std::uint64_t duplicates = 0;  // samples ignored: same sensor and utc_ns already stored
  std::uint64_t batches = 0;     // successful commits
  std::uint64_t faults = 0;      // entries into the faulted state
  std::uint64_t pruned_rows = 0;
  std::size_t buffered = 0;           // items waiting in memory now
  std::int64_t wal_budget_bytes = 0;  // current WAL budget (docs/storage.md §4)
  WriterState state = WriterState::starting;
  std::string last_error;
};

class Writer {
 public:
  // Starts the writer thread. Opening the database happens on that thread; a fault there
  // (locked, read-only, corrupt) does not fail start(): samples are buffered meanwhile.
  static std::unique_ptr<Writer> start(WriterOptions options);
  ~Writer();  // stop(): one last commit attempt, then the thread ends
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  // Poll-thread side; never waits on the disk. Returns the sample's sequence number, or 0
  // when the buffer is full (counted in overflowed).
  std::uint64_t enqueue(Sample sample) noexcept;
  bool enqueue(TowerValue value) noexcept;
  bool enqueue(Event event) noexcept;
  bool enqueue(SensorInfo sensor) noexcept;
  // An uplink's acknowledged position (docs/uplink.md): committed with the next batch, in
  // queue order, like a sample (not at once).
  bool enqueue(UplinkCursor cursor) noexcept;

  // Every sample with sequence number <= committed_seq() is durable: its batch's COMMIT
  // returned with synchronous=FULL.
  [[nodiscard]] std::uint64_t committed_seq() const noexcept {
    return committed_.load(std::memory_order_acquire);
  }
  // Called on the writer thread after each COMMIT with the new committed_seq(). Set before
  // enqueueing; keep it short.
  void set_ack_callback(std::function<void(std::uint64_t)> callback);
  // Blocks (not for the poll thread) until seq is committed or the timeout passes; commits
  // now, pending rollups included (tests, tools: what was written is then readable).
  bool wait_committed(std::uint64_t seq, std::chrono::milliseconds timeout);
  // Ask for an immediate commit of everything queued.
  void flush() noexcept;
  // Power failing (docs/storage.md §3 "What a power cut can and cannot lose"): on, it commits
  // everything buffered at once (COMMIT with synchronous=FULL: the WAL is synced) and, until
  // turned off, every item as it arrives, as events are, whatever the durability window. The
  // writer logs when the first such commit is durable.
  void set_commit_at_once(bool on) noexcept;
  [[nodiscard]] bool commit_at_once() const noexcept;
  void stop();

  [[nodiscard]] WriterStats stats() const;
  [[nodiscard]] RecoveryReport recovery() const;
  // Events accepted (enqueued, or the writer's own such as storage_fault) and not committed
  // yet, oldest first: what `plumbctl events` shows as not stored while writing is faulted.
  // At most kMaxUnstoredEventsShown (the oldest beyond are still written, just not shown).
  [[nodiscard]] std::vector<Event> unstored_events() const;
  static constexpr std::size_t kMaxUnstoredEventsShown = 1000;

  // Calibration and maintenance commands run on the writer thread in queue order (after
  // every item queued before them) in their own transaction. Not for the poll thread.
  std::future<SqlResult<std::int64_t>> add_calibration(Calibration calibration, bool activate,
                                                       std::string reason);
  std::future<SqlStatus> activate_calibration(const std::string& sensor_id,
                                              std::int64_t calibration_id, const std::string& who,
                                              const std::string& reason);
  // Activates the calibration one step back in the sensor's history, or `to` (0: none);
  // answers the calibration now active (docs/storage.md "Calibration rollback history").
  std::future<SqlResult<std::int64_t>> rollback_calibration(
      const std::string& sensor_id, const std::string& who,
      std::optional<std::int64_t> to = std::nullopt);
  std::future<SqlResult<std::int64_t>> open_session(const std::string& sensor_id,
                                                    const std::string& label,
                                                    std::int64_t start_utc_ns);
  std::future<SqlStatus> close_session(std::int64_t session_id, std::int64_t end_utc_ns);
  // Records the next pointing epoch of an open session; answers its sequence number (1..).
  // Fails (SQLITE_NOTFOUND) when the session does not exist or is closed.
  std::future<SqlResult<std::int64_t>> mark_session(std::int64_t session_id, std::int64_t utc_ns,
                                                    const std::string& note);
  // Stores a job file of a session (bytes, name, result); answers its id.
  std::future<SqlResult<std::int64_t>> add_session_file(SessionFile file);
  // Inserts (id 0) or replaces a reprocess job row; answers its id.
  std::future<SqlResult<std::int64_t>> save_reprocess_job(ReprocessJob job);
  // One bounded chunk of a reprocess job: the re-correction (as recorrect, without an event
  // per chunk) and the job's progress in one transaction.
  std::future<SqlStatus> reprocess_chunk(ReprocessJob progress, std::vector<Recorrection> updates);
  // Replaces corrected values of stored samples and rebuilds the rollups of the hours
  // touched.
  std::future<SqlStatus> recorrect(std::string sensor_id, std::vector<Recorrection> updates);
  // Sets a tower's reference epoch (docs/conventions.md §5): copies the stored tower values
  // (levels 1..n) nearest epoch_utc_ns, at most tolerance_ns away, into tower_references and
  // records an event tower_reference, in one transaction; answers the stored reference.
  // Fails with SQLITE_NOTFOUND (message for people) when no stored values are that near.
  std::future<SqlResult<TowerReference>> set_tower_reference(const std::string& tower_id,
                                                             std::int64_t epoch_utc_ns,
                                                             std::int64_t tolerance_ns,
                                                             const std::string& set_by);
  // Stores an alarm's state (docs/alarms.md "Restart"; replaces its row) and, when given, its
  // event, in one transaction, committed at once (storage/src/alarm_state.cpp). When the
  // command fails (a storage fault) the event is queued again as an ordinary event, which is
  // kept and retried; the state row then waits for the alarm's next change.
  std::future<SqlStatus> save_alarm_state(AlarmStateRow row, const std::optional<Event>& event);
  // Runs one retention step now (tests); the thread also does this periodically.
  std::future<SqlStatus> prune_now();
  // Lets tests and a configuration reload change PRAGMA max_page_count; applied at the next
  // batch or retry.
  void set_max_page_count(std::int64_t pages) noexcept { max_page_count_.store(pages); }

  struct Impl;  // the connection and its prepared statements (src/writer_db.hpp)

 private:
  struct SampleItem {
    std::uint64_t seq;
    Sample sample;
  };
  struct Command {
    std::function<SqlStatus(Impl&)> run;
    std::promise<SqlStatus> done;
    // Completes a command's value future (add_calibration, ...) when the writer answers, so
    // that callers can wait_for() it; runs on the writer thread just before `done` is set.
    std::function<void(const SqlStatus&)> then;
    bool exports_calibrations = false;
    void answer(SqlStatus result) {
      if (then) then(result);
      done.set_value(std::move(result));
    }
  };
  using Item = std::variant<SampleItem, TowerValue, Event, SensorInfo, UplinkCursor,
                            std::unique_ptr<Command>>;

  explicit Writer(WriterOptions options);
  bool push(Item item, bool bounded) noexcept;
  std::future<SqlStatus> submit(std::function<SqlStatus(Impl&)> run, bool exports_calibrations,
                                std::function<void(const SqlStatus&)> then = {});
  // submit() for a command with a value: run fills in its T&, and the future holds that value
  // when the command succeeded, else its error. The future is completed on the writer thread
  // when the command is answered, so callers can wait_for() it (a deferred one cannot be).
  template <class T>
  std::future<SqlResult<T>> submit_for_value(std::function<SqlStatus(Impl&, T&)> run,
                                             bool exports_calibrations);
  void run();
  bool ensure_open();
  SqlStatus commit_batch(std::size_t& taken, bool flush_rollups);
  void maybe_flush_rollups(bool stopping);
  void budget_wal();
  void run_command(Command& cmd);
  void enter_fault(const SqlError& error, const char* during);
  void leave_fault();
  void note_event(EventKind kind, std::string detail);
  // unstored_events(): a memo of the events not committed yet. Queued ones leave it in queue
  // order as their batch commits; the writer's own all at once (they go in every batch).
  void forget_stored_events(std::size_t queued_committed, bool own_committed);
  void maybe_prune(bool now = false);
  void wait_retry();
  // Waits (lk held on entry and return) until pred() or the deadline, on the clock.
  void wait_locked(std::unique_lock<std::mutex>& lk, MonoTime until,
                   const std::function<bool()>& pred);
  void after_open(const OpenReport& report);

  WriterOptions options_;
  Clock* clock_;
  std::thread thread_;

  mutable std::mutex mu_;  // guards incoming_, stop_, flush_, ack_callback_, last_error_
  Wakeup wake_;            // producers -> writer thread (on clock_)
  std::condition_variable committed_cv_;
  std::vector<Item> incoming_;
  MonoTime oldest_incoming_{};
  bool stop_ = false;
  bool flush_ = false;
  bool commit_at_once_ = false;  // power failing: every item commits as it arrives
  MonoTime power_sync_since_{};  // set_commit_at_once(true) not yet durable (clock_)
  bool flush_rollups_ = false;   // wait_committed(): the pending rollups too
  std::function<void(std::uint64_t)> ack_callback_;
  std::string last_error_;
  RecoveryReport recovery_;  // guarded by mu_

  std::atomic<std::uint64_t> next_seq_{0};
  std::atomic<std::uint64_t> committed_{0};
  std::atomic<std::uint64_t> overflowed_{0};
  std::atomic<std::uint64_t> duplicates_{0};
  std::atomic<std::uint64_t> batches_{0};
  std::atomic<std::uint64_t> faults_{0};
  std::atomic<std::uint64_t> pruned_{0};
  std::atomic<std::size_t> buffered_{0};
  std::atomic<WriterState> state_{WriterState::starting};
  std::atomic<std::int64_t> max_page_count_{0};
  std::atomic<std::int64_t> wal_budget_{0};

  struct UnstoredEvent {
    bool own = false;  // the writer's own (own_events_), else queued through enqueue
    Event event;
  };
  mutable std::mutex unstored_mu_;  // taken before mu_ in enqueue(Event), never after it
  std::deque<UnstoredEvent> unstored_;
  std::size_t unstored_queued_dropped_ = 0;  // queued ones left out of the memo (bound)

  // Writer-thread only.
  std::deque<Item> pending_;
  std::unique_ptr<Impl> impl_;
  std::vector<Event> own_events_;  // faults etc., written with the next successful batch
  MonoTime next_prune_{};
  MonoTime next_rollup_flush_{};
  MonoTime next_volume_warning_{};
  MonoTime fault_since_{};
  std::int64_t applied_max_page_count_ = 0;
  RetryBackoff backoff_{options_.retry_interval, options_.retry_interval_max};
  std::int64_t applied_wal_budget_ = 0;
  // Oldest raw samples to prune for the volume at the next step (docs/storage.md §4 "WAL
  // budget"): the deficit below the reserve plus the projected growth, in rows; 0 = none.
  std::int64_t volume_prune_rows_ = 0;
  std::int64_t bytes_per_sample_ = 0;  // last measured (used pages / raw rows); 0 = unknown
  MonoTime next_sample_measure_{};     // count(*) scans the table
  int last_error_code_ = 0;            // primary SQLite code of the last fault
};

template <class T>
std::future<SqlResult<T>> Writer::submit_for_value(std::function<SqlStatus(Impl&, T&)> run,
                                                   bool exports_calibrations) {
  auto out = std::make_shared<T>();
  auto promise = std::make_shared<std::promise<SqlResult<T>>>();
  auto future = promise->get_future();
  (void)submit([run = std::move(run), out](Impl& db) { return run(db, *out); },
               exports_calibrations,
               [promise, out](const SqlStatus& st) {
                 if (st) {
                   promise->set_value(*out);
                 } else {
                   promise->set_value(unexpected(st.error()));
                 }
               });
  return future;
}

}  // namespace plumb::storage
