// SPDX-License-Identifier: Apache-2.0
// The writer's connection: opening, recovery after a corrupt file, faults and their end
// (docs/storage.md §4, §6; writer.hpp).
#include <fmt/ranges.h>
#include <spdlog/spdlog.h>

#include <string>
#include <utility>

#include "plumb/storage/writer.hpp"
#include "writer_db.hpp"

namespace plumb::storage {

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

}  // namespace plumb::storage
