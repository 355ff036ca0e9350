// SPDX-License-Identifier: Apache-2.0
// The WAL budget's checkpoints (docs/storage.md §4 "WAL budget"; internal header).
#pragma once

#include <sqlite3.h>

#include <array>
#include <cstddef>
#include <cstdint>

namespace plumb::storage {

// The kinds of write whose sizes the writer learns apart: a batch commit is small, but one
// that also flushes the rollups, a retention step or an incremental vacuum can be several
// times larger, and the WAL must have room for it before it starts.
enum class WalWrite : std::uint8_t { batch, batch_with_rollups, rollups, prune, vacuum };
inline constexpr std::size_t kWalWriteKinds = 5;

// State of the WAL hook (sqlite3_wal_hook) and of the checks before a write.
struct WalBudgetHook {
  int budget_frames = 0;       // 0 = not set yet
  int last_frames = 0;         // frames in the WAL after the previous commit (0: restarted)
  int max_commit_frames = 0;   // the largest commit seen, in frames, capped at half the budget
  int last_commit_frames = 0;  // frames the latest commit added
  std::array<int, kWalWriteKinds> largest{};  // the largest write of each kind (0 = none yet)
};

// Installs the hook: after each commit, if the next commit as large as the largest one seen
// would take the WAL past the budget, the WAL is checkpointed now.
void install_wal_budget_hook(sqlite3* db, WalBudgetHook& hook, int budget_frames);

// A PASSIVE checkpoint (never waits for a reader); when it copied the whole WAL, the next
// write restarts it, and the hook counts from 0 again. Failure is harmless.
void wal_checkpoint_passive(sqlite3* db, WalBudgetHook& hook);

// Before a write of this kind: checkpoint now if the WAL plus the largest write of the kind
// seen so far (half the budget until one was seen) would pass the budget.
void wal_make_room(sqlite3* db, WalBudgetHook& hook, WalWrite kind);

// After the write: remember its size, in frames, for the next write of the kind.
void wal_learn(WalBudgetHook& hook, WalWrite kind);

}  // namespace plumb::storage
