// SPDX-License-Identifier: Apache-2.0
// Test shim, loaded with LD_PRELOAD into the real plumbd: adjtimex(2) reports the wall clock
// unsynchronised (TIME_ERROR, STA_UNSYNC) while the file named by $PLUMB_CLOCK_UNSYNC_FILE
// starts with '1', and synchronised (TIME_OK, STA_UNSYNC clear) otherwise. Read-only calls
// only (modes 0), which is all plumbd makes (daemon/src/clock.cpp); the kernel's clock is
// never touched. Lets clock_sync_test.cpp switch the state while the daemon runs.
#include <fcntl.h>
#include <sys/timex.h>
#include <unistd.h>

#include <cstdlib>
#include <cstring>

extern "C" int adjtimex(struct timex* tx) {
  bool unsync = false;
  if (const char* path = std::getenv("PLUMB_CLOCK_UNSYNC_FILE")) {
    const int fd = ::open(path, O_RDONLY | O_CLOEXEC);
    if (fd >= 0) {
      char c = '0';
      unsync = ::read(fd, &c, 1) == 1 && c == '1';
      ::close(fd);
    }
  }
  std::memset(tx, 0, sizeof *tx);
  tx->status = unsync ? STA_UNSYNC : 0;
  return unsync ? TIME_ERROR : TIME_OK;
}
