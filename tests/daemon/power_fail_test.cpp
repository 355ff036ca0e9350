// SPDX-License-Identifier: Apache-2.0
// The power-fail input (issue 12; docs/storage.md §3 "What a power cut can and cannot lose"),
// tested at its fd seam: a pipe carries the kernel's GPIO event records (linux/gpio.h
// struct gpioevent_data) where the line's event fd would, and is read by the same code
// (libgpiod's gpiod_line_event_read_fd_multiple). The Runtime runs in virtual time
// (plumb/clock.hpp), so "inside the durability window" and "at once" are exact: the edge
// commits the buffered samples without the clock moving at all.
#include "plumb/daemon/power_fail.hpp"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <linux/gpio.h>
#include <poll.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include "plumb/clock.hpp"
#include "plumb/daemon/runtime.hpp"
#include "plumb/drivers/gpio_gpiod.hpp"
#include "plumb/storage/reader.hpp"
#include "temp_dir.hpp"

namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using plumb::MonoTime;
using plumb::VirtualClock;
using plumb::drivers::AssertEdge;

// The tower of every configuration here: one level, nothing to poll.
const std::string kTower = R"(
[tower]
id = "t"
x_azimuth_deg = 0.0
height_m = 10.0
[[level]]
name = "L1"
height_m = 5.0
)";

// The write end of a pipe standing in for a line's event fd.
struct EdgePipe {
  int read_fd = -1;
  int write_fd = -1;
  EdgePipe() {
    int p[2];
    EXPECT_EQ(pipe2(p, O_CLOEXEC), 0);
    read_fd = p[0];
    write_fd = p[1];
  }
  ~EdgePipe() {
    if (write_fd >= 0) close(write_fd);
  }
  // One record as the kernel queues it (GPIOEVENT_EVENT_RISING_EDGE / _FALLING_EDGE).
  void edge(bool rising) const {
    gpioevent_data ev{};
    ev.timestamp = 1;
    ev.id = rising ? GPIOEVENT_EVENT_RISING_EDGE : GPIOEVENT_EVENT_FALLING_EDGE;
    ASSERT_EQ(write(write_fd, &ev, sizeof ev), static_cast<ssize_t>(sizeof ev));
  }
};

// What the main loop's epoll does: wait (in real time, bounded) until the fd is readable.
bool readable(int fd) {
  pollfd p{fd, POLLIN, 0};
  return poll(&p, 1, 5000) == 1 && (p.revents & (POLLIN | POLLHUP)) != 0;
}

// The records are read as the kernel's fixed-layout gpioevent_data, never through libgpiod's
// time_t-sized gpiod_line_event (docs/cross.md §3); a partial record is an error, not an edge.
TEST(PowerFailWatch, PartialEventRecordIsAnError) {
  EdgePipe pipe;
  auto input = plumb::drivers::edge_input_from_fd(pipe.read_fd, AssertEdge::falling, "pf-test");
  gpioevent_data ev{};
  ev.id = GPIOEVENT_EVENT_FALLING_EDGE;
  ASSERT_EQ(write(pipe.write_fd, &ev, sizeof ev - 4), static_cast<ssize_t>(sizeof ev - 4));
  bool asserted = false;
  const auto r = input->read_edges(asserted);
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.error().message.find("pf-test: GPIO event read of 12 bytes is not a whole number "
                                   "of 16-byte records"),
            std::string::npos)
      << r.error().message;
  EXPECT_FALSE(asserted);
}

TEST(PowerFailWatch, EdgesThroughTheEventFd) {
  EdgePipe pipe;
  std::vector<std::pair<bool, std::string>> calls;
  plumb::daemon::PowerFailWatch watch(
      plumb::drivers::edge_input_from_fd(pipe.read_fd, AssertEdge::falling, "pf-test"),
      [&](bool asserted, const std::string& detail) { calls.emplace_back(asserted, detail); });
  watch.start();  // not asserted at start: nothing happens
  EXPECT_TRUE(calls.empty());

  pipe.edge(false);  // falling: the supervisor's PFO asserts
  ASSERT_TRUE(readable(watch.fd()));
  EXPECT_TRUE(watch.on_ready());
  ASSERT_EQ(calls.size(), 1u);
  EXPECT_TRUE(calls[0].first);
  EXPECT_NE(calls[0].second.find("pf-test asserted"), std::string::npos) << calls[0].second;
  EXPECT_TRUE(watch.asserted());

  pipe.edge(true);  // released
  ASSERT_TRUE(readable(watch.fd()));
  EXPECT_TRUE(watch.on_ready());
  ASSERT_EQ(calls.size(), 2u);
  EXPECT_FALSE(calls[1].first);

  // A glitch (falling then rising, read in one go) leaves the state: no action, both counted.
  pipe.edge(false);
  pipe.edge(true);
  ASSERT_TRUE(readable(watch.fd()));
  EXPECT_TRUE(watch.on_ready());
  EXPECT_EQ(calls.size(), 2u);
  EXPECT_EQ(watch.edges(), 4u);
  // Nothing queued (a spurious wake-up): no error, no action (the fd is non-blocking).
  EXPECT_TRUE(watch.on_ready());
  EXPECT_EQ(calls.size(), 2u);

  // The line goes away (EOF, a short record): reported, so that the loop stops watching it.
  close(pipe.write_fd);
  pipe.write_fd = -1;
  ASSERT_TRUE(readable(watch.fd()));
  EXPECT_FALSE(watch.on_ready());
  EXPECT_EQ(calls.size(), 2u);
}

TEST(PowerFailWatch, RisingEdgeInputAndAssertedAtStart) {
  EdgePipe pipe;
  std::vector<bool> calls;
  plumb::daemon::PowerFailWatch watch(
      plumb::drivers::edge_input_from_fd(pipe.read_fd, AssertEdge::rising, "pf-hi", true),
      [&](bool asserted, const std::string&) { calls.push_back(asserted); });
  watch.start();  // a start during a brown-out acts at once
  ASSERT_EQ(calls, std::vector<bool>{true});
  pipe.edge(false);  // on a rising-edge input, falling is the release
  ASSERT_TRUE(readable(watch.fd()));
  EXPECT_TRUE(watch.on_ready());
  EXPECT_EQ(calls, (std::vector<bool>{true, false}));
}

TEST(PowerFailInput, MissingChipIsReportedNotFatal) {
  auto cfg = plumb::config::parse(kTower + R"([storage]
power_fail_chip = "plumb-no-such-chip"
power_fail_line = 3
)",
                                  "pf.toml");
  ASSERT_TRUE(cfg) << cfg.error().message();
  EXPECT_EQ(plumb::daemon::open_power_fail_input(*cfg), nullptr);
  cfg->storage.power_fail_chip.clear();
  EXPECT_EQ(plumb::daemon::open_power_fail_input(*cfg), nullptr);  // none configured
}

TEST(PowerFailInput, RealChipOrSkip) {
  const char* chip = std::getenv("PLUMB_TEST_GPIO_CHIP");  // e.g. a gpio-sim bank
  if (!plumb::drivers::gpio_chip_present() || chip == nullptr)
    GTEST_SKIP() << "no /dev/gpiochip* (no gpio-sim or gpio-mockup here) or "
                    "PLUMB_TEST_GPIO_CHIP unset: the libgpiod edge request is not exercised "
                    "(its event records are, through the pipe above)";
  plumb::drivers::GpioEdgeConfig c;
  c.chip = chip;
  c.offset = 0;
  auto in = plumb::drivers::open_gpio_edge_input(c);
  ASSERT_TRUE(in.has_value()) << in.error().message;
  EXPECT_GE((*in)->fd(), 0);
  bool asserted = (*in)->initially_asserted();
  auto n = (*in)->read_edges(asserted);  // nothing queued yet: no error, no edge
  ASSERT_TRUE(n.has_value()) << n.error().message;
}

// A Runtime without buses (nothing polls: the only threads are the pipeline and the writer)
// on a VirtualClock, with a 30 s durability window. Samples are handed to its writer as the
// pipeline hands them.
class RuntimeVirtualTime : public ::testing::Test {
 protected:
  static constexpr std::size_t kThreads = 2;  // pipeline + storage writer
  static constexpr std::int64_t kS = plumb::kNsPerS;

  void SetUp() override {
    dir_ = tmp_.path();
    auto cfg = plumb::config::parse(kTower + R"([storage]
durability_window_s = 30
)",
                                    "vt.toml");
    ASSERT_TRUE(cfg) << cfg.error().message();
    cfg->storage.path = (dir_ / "plumb.db").string();
    db_ = cfg->storage.path;
    // daemon_start is an event: committed at once; then every thread waits.
    ASSERT_NO_FATAL_FAILURE(start_runtime(std::move(*cfg)));
  }
  void TearDown() override { rt_.reset(); }
  // The runtime on `cfg` with the virtual clock, once every thread waits on it.
  void start_runtime(plumb::config::Config cfg) {
    plumb::daemon::RuntimeOptions opt;
    opt.clock = &clock_;
    auto rt = plumb::daemon::Runtime::start(std::move(cfg), opt);
    ASSERT_TRUE(rt) << rt.error().message;
    rt_ = std::move(*rt);
    ASSERT_TRUE(settle());
  }
  // Every thread blocked on the clock (the writer done with what it was woken for).
  bool settle() { return clock_.wait_blocked(kThreads); }
  std::uint64_t sample(int i) {
    plumb::storage::Sample s;
    s.sensor_id = "s1";
    s.time = clock_.stamp();
    s.time.utc_ns += i;  // distinct keys within one virtual instant
    s.x_deg = 0.001 * i;
    return rt_->writer().enqueue(std::move(s));
  }
  std::vector<std::string> event_kinds() {
    auto r = plumb::storage::Reader::open(db_);
    EXPECT_TRUE(r) << r.error().message;
    std::vector<std::string> out;
    if (!r) return out;
    auto ev = r->events(0, std::numeric_limits<std::int64_t>::max());
    EXPECT_TRUE(ev) << ev.error().message;
    if (ev) {
      for (const auto& e : *ev) out.push_back(plumb::storage::to_string(e.event.kind));
    }
    return out;
  }

  VirtualClock clock_;
  plumb::testing::TempDir tmp_{"plumb-pf"};
  fs::path dir_;
  std::string db_;
  std::unique_ptr<plumb::daemon::Runtime> rt_;
};

TEST_F(RuntimeVirtualTime, SamplesCommitAtTheEndOfTheWindow) {
  std::uint64_t last = 0;
  for (int i = 1; i <= 5; ++i) last = sample(i);
  ASSERT_GT(last, 0u);
  // 29.9 s of virtual time: the writer waits out its window (and its retention timer).
  ASSERT_TRUE(clock_.run_for(29'900ms, kThreads));
  ASSERT_TRUE(settle());
  EXPECT_LT(rt_->writer().committed_seq(), last) << "committed inside the durability window";
  ASSERT_TRUE(clock_.run_for(200ms, kThreads));
  ASSERT_TRUE(settle());
  EXPECT_EQ(rt_->writer().committed_seq(), last);
  EXPECT_EQ(rt_->health().samples_committed, last);
}

TEST_F(RuntimeVirtualTime, PowerFailEdgeCommitsTheWindowAtOnce) {
  EdgePipe pipe;
  plumb::daemon::PowerFailWatch watch(
      plumb::drivers::edge_input_from_fd(pipe.read_fd, AssertEdge::falling, "pf"),
      [&](bool asserted, const std::string& detail) { rt_->power_fail(asserted, detail); });
  watch.start();
  std::uint64_t last = 0;
  for (int i = 1; i <= 8; ++i) last = sample(i);
  ASSERT_TRUE(clock_.run_for(10s, kThreads));  // a third of the way into the window
  ASSERT_TRUE(settle());
  ASSERT_LT(rt_->writer().committed_seq(), last);
  const MonoTime edge_at = clock_.now();

  pipe.edge(false);  // the supply is failing
  ASSERT_TRUE(readable(watch.fd()));
  ASSERT_TRUE(watch.on_ready());
  // The writer commits without the clock moving: not the window, the edge.
  ASSERT_TRUE(settle());
  EXPECT_EQ(clock_.now(), edge_at);
  EXPECT_EQ(rt_->writer().committed_seq(), last);
  EXPECT_TRUE(rt_->writer().commit_at_once());

  // While it is asserted every sample commits as it arrives, still at the same instant.
  const std::uint64_t during = sample(100);
  ASSERT_TRUE(settle());
  EXPECT_EQ(rt_->writer().committed_seq(), during);
  EXPECT_EQ(clock_.now(), edge_at);

  // Released (the supply held): the window applies again.
  pipe.edge(true);
  ASSERT_TRUE(readable(watch.fd()));
  ASSERT_TRUE(watch.on_ready());
  ASSERT_TRUE(settle());
  EXPECT_FALSE(rt_->writer().commit_at_once());
  const std::uint64_t after = sample(200);
  ASSERT_TRUE(clock_.run_for(29s, kThreads));
  ASSERT_TRUE(settle());
  EXPECT_LT(rt_->writer().committed_seq(), after);
  ASSERT_TRUE(clock_.run_for(2s, kThreads));
  ASSERT_TRUE(settle());
  EXPECT_EQ(rt_->writer().committed_seq(), after);

  const auto kinds = event_kinds();
  EXPECT_EQ(std::count(kinds.begin(), kinds.end(), "power_fail"), 1);
  EXPECT_EQ(std::count(kinds.begin(), kinds.end(), "power_restored"), 1);
}

// Rollups are written once per flush interval (WriterOptions::rollup_flush_interval, 600 s;
// docs/storage.md §3 "Rollups"), not with every commit: in virtual time the committed
// samples have no stored minute row until the interval since the writer started is over.
TEST_F(RuntimeVirtualTime, RollupsAreStoredOncePerFlushInterval) {
  const MonoTime started = clock_.now();
  const std::uint64_t last = sample(1);
  const std::int64_t utc = clock_.stamp().utc_ns;
  ASSERT_TRUE(clock_.run_for(31s, kThreads));  // past the window: committed
  ASSERT_TRUE(settle());
  ASSERT_EQ(rt_->writer().committed_seq(), last);
  const auto minute_rows = [&] {
    auto r = plumb::storage::Reader::open(db_);
    EXPECT_TRUE(r) << r.error().message;
    if (!r) return std::size_t{0};
    auto rows = r->rollups("s1", 60, utc - 3600 * kS, utc + 3600 * kS);
    EXPECT_TRUE(rows) << rows.error().message;
    return rows ? rows->size() : std::size_t{0};
  };
  EXPECT_EQ(minute_rows(), 0u);
  ASSERT_TRUE(clock_.run_until(started + 590s, kThreads));
  ASSERT_TRUE(settle());
  EXPECT_EQ(minute_rows(), 0u) << "rollups written before the flush interval";
  ASSERT_TRUE(clock_.run_until(started + 603s, kThreads));
  ASSERT_TRUE(settle());
  EXPECT_EQ(minute_rows(), 1u);
}

// The writer's fault back-off runs on the Runtime's clock too (docs/storage.md §4: 1 s,
// doubling to 8 s): storage under a path that cannot be a directory (a regular file in the
// way, which stops root as well) is retried at exactly those virtual delays, the samples
// wait in memory, and once the path is fixed the next retry commits every one of them.
TEST_F(RuntimeVirtualTime, StorageFaultBackOffInVirtualTime) {
  rt_.reset();
  const fs::path blocker = dir_ / "not-a-dir";
  { std::ofstream(blocker) << "x"; }
  auto cfg = plumb::config::parse(kTower, "vt.toml");
  ASSERT_TRUE(cfg) << cfg.error().message();
  cfg->storage.path = (blocker / "plumb.db").string();
  ASSERT_NO_FATAL_FAILURE(start_runtime(std::move(*cfg)));
  EXPECT_EQ(rt_->health().storage_state, "faulted");
  const std::uint64_t last = sample(1);
  ASSERT_GT(last, 0u);
  // The pipeline waits without a deadline; the only deadline is the writer's next retry.
  for (const std::chrono::seconds delay : {1s, 2s, 4s, 8s, 8s}) {
    ASSERT_TRUE(settle());
    EXPECT_EQ((clock_.next_deadline() - clock_.now()).count(), plumb::Nanos(delay).count());
    ASSERT_TRUE(clock_.run_for(delay, kThreads));
  }
  ASSERT_TRUE(settle());
  EXPECT_EQ(rt_->writer().committed_seq(), 0u);
  EXPECT_EQ(rt_->health().storage_state, "faulted");
  // Fixed: the next retry (8 s later) opens the database and commits what waited.
  fs::remove(blocker);
  fs::create_directories(blocker);
  ASSERT_TRUE(clock_.run_for(8s, kThreads));
  ASSERT_TRUE(settle());
  EXPECT_EQ(rt_->writer().committed_seq(), last);
  EXPECT_EQ(rt_->health().storage_state, "healthy");
}

}  // namespace
