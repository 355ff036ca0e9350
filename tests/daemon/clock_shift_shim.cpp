// SPDX-License-Identifier: Apache-2.0
// Test shim, loaded with LD_PRELOAD into the real plumbd: shifts CLOCK_REALTIME (and
// gettimeofday, time) by a number of seconds read from the file named by
// $PLUMB_CLOCK_SHIFT_FILE, re-read whenever the file changes. Writing "-86400" into it steps
// the daemon's wall clock back one day while it runs; CLOCK_MONOTONIC is left alone. The
// kernel sees no clock set, so this exercises the realtime-minus-monotonic comparison of
// daemon/include/plumb/daemon/clock_step.hpp.
#include <dlfcn.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <sys/time.h>
#include <time.h>
#include <unistd.h>

#include <atomic>
#include <cstdint>
#include <cstdlib>

namespace {

using clock_gettime_fn = int (*)(clockid_t, timespec*);

std::atomic<std::int64_t> g_shift_s{0};
std::atomic<std::int64_t> g_seen_mtime_ns{-1};

std::int64_t shift_s() {
  const char* path = std::getenv("PLUMB_CLOCK_SHIFT_FILE");
  if (path == nullptr) return 0;
  struct stat st {};
  if (::stat(path, &st) != 0) return g_shift_s.load();
  const std::int64_t mtime_ns = static_cast<std::int64_t>(st.st_mtim.tv_sec) * 1'000'000'000 +
                                st.st_mtim.tv_nsec + static_cast<std::int64_t>(st.st_size);
  if (mtime_ns != g_seen_mtime_ns.load()) {
    const int fd = ::open(path, O_RDONLY | O_CLOEXEC);
    if (fd >= 0) {
      char buf[32] = {};
      const ssize_t n = ::read(fd, buf, sizeof buf - 1);
      ::close(fd);
      if (n > 0) {
        g_shift_s.store(std::strtoll(buf, nullptr, 10));
        g_seen_mtime_ns.store(mtime_ns);
      }
    }
  }
  return g_shift_s.load();
}

clock_gettime_fn real_clock_gettime() {
  static const auto fn = reinterpret_cast<clock_gettime_fn>(::dlsym(RTLD_NEXT, "clock_gettime"));
  return fn;
}

}  // namespace

extern "C" {

int clock_gettime(clockid_t id, timespec* ts) {
  const int r = real_clock_gettime()(id, ts);
  if (r == 0 && (id == CLOCK_REALTIME || id == CLOCK_REALTIME_COARSE)) {
    ts->tv_sec += static_cast<time_t>(shift_s());
  }
  return r;
}

int gettimeofday(struct timeval* tv, void* /*tz*/) {
  timespec ts{};
  const int r = clock_gettime(CLOCK_REALTIME, &ts);
  if (r == 0) {
    tv->tv_sec = ts.tv_sec;
    tv->tv_usec = static_cast<suseconds_t>(ts.tv_nsec / 1000);
  }
  return r;
}

time_t time(time_t* out) {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  if (out != nullptr) *out = ts.tv_sec;
  return ts.tv_sec;
}

}  // extern "C"
