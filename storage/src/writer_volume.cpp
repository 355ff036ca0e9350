// SPDX-License-Identifier: Apache-2.0
// The writer's use of the volume: retention, pruning for space, and the WAL budget
// (docs/storage.md §3 "Retention", §4 "WAL budget"; writer.hpp).
#include <spdlog/spdlog.h>
#include <sys/stat.h>
#include <sys/statvfs.h>

#include <algorithm>
#include <string>

#include "plumb/storage/writer.hpp"
#include "writer_db.hpp"

namespace plumb::storage {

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

}  // namespace plumb::storage
