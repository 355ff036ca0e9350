// SPDX-License-Identifier: Apache-2.0
// Test VFS "powercut": keeps every write in memory until xSync, so a simulated power cut
// loses exactly the writes that were never synced (model in docs/storage.md).
#pragma once

#include <cstdint>

namespace plumb::storage::test {

inline constexpr const char* kPowercutVfs = "powercut";

// Registers the shim over the default VFS (idempotent; not made the default).
void register_powercut_vfs();

// Power off: discards the unsynced writes and truncates of every open file; from now on
// every read, write, sync, open and delete through the shim fails with an I/O error.
void powercut_cut();
// Cut the power from inside the I/O path: the ops-th xWrite or xSync from now on does not
// happen and the cut takes place at that instant (mid-transaction, mid-checkpoint, ...).
void powercut_arm(std::uint64_t ops);
// Power back on: I/O works again, on what was durable at the cut.
void powercut_restore();

// Fault injection instead of a cut: when code != 0, xWrite fails with that SQLite code
// (SQLITE_FULL for a full disk, SQLITE_IOERR_WRITE for a read-only remount), nothing is
// lost. 0 turns it off.
void powercut_fail_writes(int code);

struct PowercutStats {
  std::uint64_t synced_writes = 0;   // writes that reached the durable file
  std::uint64_t dropped_writes = 0;  // writes lost at cuts
  std::uint64_t dropped_bytes = 0;
  std::uint64_t cuts = 0;
};
PowercutStats powercut_stats();

}  // namespace plumb::storage::test
