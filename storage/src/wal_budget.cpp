// SPDX-License-Identifier: Apache-2.0
// The WAL budget's checkpoints (docs/storage.md §4 "WAL budget"): wal_budget.hpp.
#include "wal_budget.hpp"

#include <algorithm>

namespace plumb::storage {
namespace {

std::size_t index_of(WalWrite kind) { return static_cast<std::size_t>(kind); }

// sqlite3_wal_hook callback ("Write-Ahead Logging"): frames = the WAL's frames after this
// commit; fewer than before means the WAL restarted with this commit.
int checkpoint_within_budget(void* arg, sqlite3* db, const char* /*name*/, int frames) {
  auto& h = *static_cast<WalBudgetHook*>(arg);
  const int grew = frames >= h.last_frames ? frames - h.last_frames : frames;
  h.last_commit_frames = grew;
  // At most half the budget: one outsized commit (a recorrection) would otherwise make every
  // later commit checkpoint. The writes known to be large are checked before they start
  // (wal_make_room).
  h.max_commit_frames = std::min(std::max(h.max_commit_frames, grew), h.budget_frames / 2);
  h.last_frames = frames;
  if (h.budget_frames > 0 && frames + h.max_commit_frames > h.budget_frames) {
    wal_checkpoint_passive(db, h);
  }
  return SQLITE_OK;
}

}  // namespace

void install_wal_budget_hook(sqlite3* db, WalBudgetHook& hook, int budget_frames) {
  hook.budget_frames = budget_frames;
  sqlite3_wal_hook(db, checkpoint_within_budget, &hook);
}

void wal_checkpoint_passive(sqlite3* db, WalBudgetHook& hook) {
  int log_frames = -1;
  int copied_frames = -1;
  const int rc = sqlite3_wal_checkpoint_v2(db, nullptr, SQLITE_CHECKPOINT_PASSIVE, &log_frames,
                                           &copied_frames);
  // Every frame copied into the database file: the next writer starts the WAL from its
  // beginning ("sqlite3_wal_checkpoint_v2"). A reader on an old snapshot would keep it
  // growing instead; the hook then sees frames above 0 and counts them as this commit's,
  // which only makes the next check more careful.
  if (rc == SQLITE_OK && log_frames >= 0 && copied_frames == log_frames) hook.last_frames = 0;
}

void wal_make_room(sqlite3* db, WalBudgetHook& hook, WalWrite kind) {
  hook.last_commit_frames = 0;
  if (hook.budget_frames <= 0 || hook.last_frames == 0) return;
  const int seen = hook.largest.at(index_of(kind));
  const int expect = seen > 0 ? seen : hook.budget_frames / 2;
  if (hook.last_frames + expect > hook.budget_frames) wal_checkpoint_passive(db, hook);
}

void wal_learn(WalBudgetHook& hook, WalWrite kind) {
  int& seen = hook.largest.at(index_of(kind));
  seen = std::max(seen, hook.last_commit_frames);
}

}  // namespace plumb::storage
