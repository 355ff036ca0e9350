// SPDX-License-Identifier: Apache-2.0
// The "powercut" SQLite VFS shim: unsynced writes live in memory and vanish at a cut.
//
// Model. The wrapped (real) file holds what is durable. xWrite and xTruncate are recorded
// per file in memory; xRead returns durable data overlaid with the recorded changes, so
// SQLite sees its own writes. xSync applies the recorded changes to the real file, in
// order, which makes them durable. A cut discards every file's recorded changes at once.
// Creating and deleting files is treated as durable immediately (directory entries are not
// modelled), but deletes fail after a cut. Memory-mapped I/O is not offered (io_methods
// version 2) and the -shm wal-index passes straight through: it is not durable data, and
// SQLite rebuilds it from the WAL when the first connection opens after the cut.
#include "powercut_vfs.hpp"

#include <sqlite3.h>

#include <algorithm>
#include <cstddef>
#include <cstring>
#include <mutex>
#include <new>
#include <optional>
#include <set>
#include <vector>

namespace plumb::storage::test {
namespace {

struct Write {
  sqlite3_int64 offset;
  std::vector<unsigned char> bytes;
};

struct Pending {
  sqlite3_file* real = nullptr;
  std::vector<Write> writes;
  std::optional<sqlite3_int64> truncate_to;  // smallest pending truncate
  sqlite3_int64 logical_size = 0;
};

struct PcFile {
  sqlite3_file base;   // pMethods; must be first
  sqlite3_file* real;  // the wrapped file, allocated after this struct at kRealOffset
  Pending* pending;
};
// The wrapped file starts at the next 8-byte boundary (SQLite's allocations are 8-byte
// aligned): the default VFS's file holds 64-bit members, 8-byte aligned on armhf too, where
// sizeof(PcFile) is 12 (docs/cross.md §3).
constexpr std::size_t kFileAlign = 8;
constexpr std::size_t kRealOffset = (sizeof(PcFile) + kFileAlign - 1) / kFileAlign * kFileAlign;
static_assert(alignof(sqlite3_int64) <= kFileAlign && alignof(double) <= kFileAlign);

std::mutex g_mu;
sqlite3_vfs* g_real = nullptr;
sqlite3_vfs g_vfs;
bool g_dead = false;
int g_fail_code = 0;
std::set<Pending*> g_open;
PowercutStats g_stats;
std::uint64_t g_countdown = 0;  // 0 = not armed

void cut_locked();

// True when this operation is the armed one: the power goes off instead.
bool trips_locked() {
  if (g_countdown == 0) return false;
  if (--g_countdown != 0) return false;
  cut_locked();
  return true;
}
sqlite3_io_methods g_methods;

PcFile* pc(sqlite3_file* f) { return reinterpret_cast<PcFile*>(f); }

int x_close(sqlite3_file* file) {
  std::lock_guard lk(g_mu);
  PcFile* f = pc(file);
  g_open.erase(f->pending);
  delete f->pending;
  f->pending = nullptr;
  return f->real->pMethods->xClose(f->real);
}

int x_read(sqlite3_file* file, void* out, int amount, sqlite3_int64 offset) {
  std::lock_guard lk(g_mu);
  if (g_dead) return SQLITE_IOERR_READ;
  PcFile* f = pc(file);
  auto* buf = static_cast<unsigned char*>(out);
  int rc = f->real->pMethods->xRead(f->real, out, amount, offset);
  if (rc != SQLITE_OK && rc != SQLITE_IOERR_SHORT_READ) return rc;
  Pending& p = *f->pending;
  const sqlite3_int64 end = offset + amount;
  if (p.truncate_to && end > *p.truncate_to) {
    const sqlite3_int64 from = std::max(offset, *p.truncate_to);
    std::memset(buf + (from - offset), 0, static_cast<std::size_t>(end - from));
  }
  for (const Write& w : p.writes) {
    const sqlite3_int64 w_end = w.offset + static_cast<sqlite3_int64>(w.bytes.size());
    const sqlite3_int64 lo = std::max(offset, w.offset);
    const sqlite3_int64 hi = std::min(end, w_end);
    if (lo < hi)
      std::memcpy(buf + (lo - offset), w.bytes.data() + (lo - w.offset),
                  static_cast<std::size_t>(hi - lo));
  }
  if (end > p.logical_size) {
    const sqlite3_int64 from = std::max(offset, p.logical_size);
    std::memset(buf + (from - offset), 0, static_cast<std::size_t>(end - from));
    return SQLITE_IOERR_SHORT_READ;
  }
  return SQLITE_OK;
}

int x_write(sqlite3_file* file, const void* data, int amount, sqlite3_int64 offset) {
  std::lock_guard lk(g_mu);
  if (g_dead) return SQLITE_IOERR_WRITE;
  if (g_fail_code != 0) return g_fail_code;
  if (trips_locked()) return SQLITE_IOERR_WRITE;
  Pending& p = *pc(file)->pending;
  const auto* b = static_cast<const unsigned char*>(data);
  p.writes.push_back({offset, std::vector<unsigned char>(b, b + amount)});
  p.logical_size = std::max(p.logical_size, offset + amount);
  return SQLITE_OK;
}

int x_truncate(sqlite3_file* file, sqlite3_int64 size) {
  std::lock_guard lk(g_mu);
  if (g_dead) return SQLITE_IOERR_TRUNCATE;
  Pending& p = *pc(file)->pending;
  for (auto& w : p.writes) {
    const sqlite3_int64 w_end = w.offset + static_cast<sqlite3_int64>(w.bytes.size());
    if (w_end > size)
      w.bytes.resize(static_cast<std::size_t>(std::max<sqlite3_int64>(0, size - w.offset)));
  }
  std::erase_if(p.writes, [](const Write& w) { return w.bytes.empty(); });
  p.truncate_to = p.truncate_to ? std::min(*p.truncate_to, size) : size;
  p.logical_size = std::min(p.logical_size, size);
  return SQLITE_OK;
}

int x_sync(sqlite3_file* file, int flags) {
  std::lock_guard lk(g_mu);
  if (g_dead) return SQLITE_IOERR_FSYNC;
  if (trips_locked()) return SQLITE_IOERR_FSYNC;
  PcFile* f = pc(file);
  Pending& p = *f->pending;
  if (p.truncate_to) {
    if (int rc = f->real->pMethods->xTruncate(f->real, *p.truncate_to); rc != SQLITE_OK) return rc;
    p.truncate_to.reset();
  }
  for (const Write& w : p.writes) {
    const int rc = f->real->pMethods->xWrite(f->real, w.bytes.data(),
                                             static_cast<int>(w.bytes.size()), w.offset);
    if (rc != SQLITE_OK) return rc;
    ++g_stats.synced_writes;
  }
  p.writes.clear();
  // The real file's page cache now stands for the disk in this model; no fsync needed.
  (void)flags;
  return SQLITE_OK;
}

int x_file_size(sqlite3_file* file, sqlite3_int64* size) {
  std::lock_guard lk(g_mu);
  if (g_dead) return SQLITE_IOERR_FSTAT;
  *size = pc(file)->pending->logical_size;
  return SQLITE_OK;
}

int x_lock(sqlite3_file* f, int l) { return pc(f)->real->pMethods->xLock(pc(f)->real, l); }
int x_unlock(sqlite3_file* f, int l) { return pc(f)->real->pMethods->xUnlock(pc(f)->real, l); }
int x_check_reserved(sqlite3_file* f, int* out) {
  return pc(f)->real->pMethods->xCheckReservedLock(pc(f)->real, out);
}
int x_file_control(sqlite3_file* f, int op, void* arg) {
  // Size hints would grow the real file behind the model's back.
  if (op == SQLITE_FCNTL_SIZE_HINT || op == SQLITE_FCNTL_CHUNK_SIZE) return SQLITE_NOTFOUND;
  return pc(f)->real->pMethods->xFileControl(pc(f)->real, op, arg);
}
int x_sector_size(sqlite3_file* f) { return pc(f)->real->pMethods->xSectorSize(pc(f)->real); }
int x_device_chars(sqlite3_file* f) {
  return pc(f)->real->pMethods->xDeviceCharacteristics(pc(f)->real);
}
int x_shm_map(sqlite3_file* f, int pg, int sz, int extend, void volatile** pp) {
  return pc(f)->real->pMethods->xShmMap(pc(f)->real, pg, sz, extend, pp);
}
int x_shm_lock(sqlite3_file* f, int offset, int n, int flags) {
  return pc(f)->real->pMethods->xShmLock(pc(f)->real, offset, n, flags);
}
void x_shm_barrier(sqlite3_file* f) { pc(f)->real->pMethods->xShmBarrier(pc(f)->real); }
int x_shm_unmap(sqlite3_file* f, int del) {
  return pc(f)->real->pMethods->xShmUnmap(pc(f)->real, del);
}

int x_open(sqlite3_vfs*, sqlite3_filename name, sqlite3_file* file, int flags, int* out_flags) {
  PcFile* f = pc(file);
  f->base.pMethods = nullptr;
  {
    std::lock_guard lk(g_mu);
    if (g_dead) return SQLITE_CANTOPEN;
  }
  f->real =
      static_cast<sqlite3_file*>(static_cast<void*>(reinterpret_cast<char*>(file) + kRealOffset));
  const int rc = g_real->xOpen(g_real, name, f->real, flags, out_flags);
  if (rc != SQLITE_OK) return rc;
  if (f->real->pMethods == nullptr) return SQLITE_CANTOPEN;
  auto* p = new Pending;
  std::lock_guard lk(g_mu);
  sqlite3_int64 size = 0;
  f->real->pMethods->xFileSize(f->real, &size);
  p->logical_size = size;
  p->real = f->real;
  f->pending = p;
  g_open.insert(p);
  f->base.pMethods = &g_methods;
  return SQLITE_OK;
}

int x_delete(sqlite3_vfs*, const char* name, int sync_dir) {
  {
    std::lock_guard lk(g_mu);
    if (g_dead) return SQLITE_IOERR_DELETE;
  }
  return g_real->xDelete(g_real, name, sync_dir);
}

}  // namespace

void register_powercut_vfs() {
  std::lock_guard lk(g_mu);
  if (g_real != nullptr) return;
  g_real = sqlite3_vfs_find(nullptr);
  g_vfs = *g_real;
  g_vfs.zName = kPowercutVfs;
  g_vfs.szOsFile = static_cast<int>(kRealOffset) + g_real->szOsFile;
  g_vfs.xOpen = x_open;
  g_vfs.xDelete = x_delete;
  g_vfs.pNext = nullptr;
  g_methods = sqlite3_io_methods{};
  g_methods.iVersion = 2;
  g_methods.xClose = x_close;
  g_methods.xRead = x_read;
  g_methods.xWrite = x_write;
  g_methods.xTruncate = x_truncate;
  g_methods.xSync = x_sync;
  g_methods.xFileSize = x_file_size;
  g_methods.xLock = x_lock;
  g_methods.xUnlock = x_unlock;
  g_methods.xCheckReservedLock = x_check_reserved;
  g_methods.xFileControl = x_file_control;
  g_methods.xSectorSize = x_sector_size;
  g_methods.xDeviceCharacteristics = x_device_chars;
  g_methods.xShmMap = x_shm_map;
  g_methods.xShmLock = x_shm_lock;
  g_methods.xShmBarrier = x_shm_barrier;
  g_methods.xShmUnmap = x_shm_unmap;
  sqlite3_vfs_register(&g_vfs, 0);
}

namespace {
void cut_locked() {
  for (Pending* p : g_open) {
    g_stats.dropped_writes += p->writes.size();
    for (const auto& w : p->writes) g_stats.dropped_bytes += w.bytes.size();
    p->writes.clear();
    p->truncate_to.reset();
    sqlite3_int64 size = 0;
    p->real->pMethods->xFileSize(p->real, &size);
    p->logical_size = size;
  }
  ++g_stats.cuts;
  g_dead = true;
  g_countdown = 0;
}
}  // namespace

void powercut_cut() {
  std::lock_guard lk(g_mu);
  cut_locked();
}

void powercut_arm(std::uint64_t ops) {
  std::lock_guard lk(g_mu);
  g_countdown = ops;
}

void powercut_restore() {
  std::lock_guard lk(g_mu);
  g_dead = false;
}

void powercut_fail_writes(int code) {
  std::lock_guard lk(g_mu);
  g_fail_code = code;
}

PowercutStats powercut_stats() {
  std::lock_guard lk(g_mu);
  return g_stats;
}

}  // namespace plumb::storage::test
