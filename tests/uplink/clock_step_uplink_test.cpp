// SPDX-License-Identifier: Apache-2.0
// Issue 14: samples stamped after a step of the wall clock back are sent (docs/uplink.md
// "Clock steps"). The real plumbd, its wall clock stepped back 12 s by an LD_PRELOAD shim
// (tests/daemon/clock_shift_shim.cpp) while it publishes to the real mosquitto: the rows it
// stores after the step sort before keys it had already read. The streams are held at a
// cursor before the step, and once the clock has passed what was read they are sent again
// from there: every stored sample arrives (some twice: duplicates by key). And the same step
// taken while plumbd is stopped: started again with its clock behind the stored cursor, the
// samples it stamps before that cursor arrive too.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <map>
#include <set>

#include "broker_fixture.hpp"
#include "daemon_fixture.hpp"
#include "plumb/time.hpp"
#include "uplink_test_util.hpp"

namespace {

using namespace plumb::testing;
using namespace std::chrono_literals;
using namespace plumb::testing::uplink;  // uplink_test_util.hpp

constexpr long kStepBackS = 12;

void set_shift(const std::string& path, long seconds) {
  const std::string tmp = path + ".tmp";
  std::ofstream(tmp) << seconds << "\n";
  std::rename(tmp.c_str(), path.c_str());
}

// plumbd's environment for the clock-shift shim, which shifts its wall clock by the seconds
// in `shift_file` (starting at 0).
std::map<std::string, std::string> clock_shift_env(const std::string& shift_file) {
  set_shift(shift_file, 0);
  return {{"LD_PRELOAD", PLUMB_CLOCK_SHIFT_SHIM},
          {"PLUMB_CLOCK_SHIFT_FILE", shift_file},
          // The shim comes before ASan's runtime in the preload list.
          {"ASAN_OPTIONS", "verify_asan_link_order=0"}};
}

// Waits until plumbd's uplink is connected to the broker.
::testing::AssertionResult uplink_connected(const Daemon& d) {
  if (wait_until([&] { return status(d)["uplink"]["state"] == "connected"; }, 20s))
    return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << status(d).dump() << d.log();
}

// The stored cursor of the samples stream (sqlite3 CLI), 0 when there is none.
std::int64_t stored_samples_cursor(const Daemon& d) {
  const std::string out = d.dir() / "cursor.txt";
  std::system(("sqlite3 -cmd '.timeout 5000' '" + d.dir() / "state/plumb.db" +
               "' \"SELECT key_utc_ns FROM uplink_cursors WHERE stream = 'samples'\" > '" + out +
               "'")
                  .c_str());
  std::ifstream in(out);
  std::int64_t c = 0;
  in >> c;
  return c;
}

// Every stored sample up to 2 s before the newest has arrived (after deduplication).
bool all_stored_arrived(const Daemon& d, const Broker& b, std::size_t* missing,
                        std::size_t* checked) {
  const auto stored = stored_samples(d);
  if (stored.empty()) return false;
  bool in_order = true;
  const auto got = first_arrivals(b, &in_order);
  std::set<std::int64_t> u;
  if (!got.empty()) u.insert(got.begin()->second.begin(), got.begin()->second.end());
  *missing = *checked = 0;
  for (auto t : stored) {
    if (t >= stored.back() - 2'000'000'000) continue;
    ++*checked;
    *missing += u.count(t) == 0;
  }
  return *missing == 0;
}

// The broker and its subscriber are started by the fixture.
using UplinkClockStep = BrokerTest;

TEST_F(UplinkClockStep, SamplesStampedAfterAStepBackAreSent) {
  TempDir shift_dir;
  const std::string shift = shift_dir / "shift";
  Daemon d(uplink_section(broker_), clock_shift_env(shift));
  ASSERT_TRUE(d.ready()) << d.log();
  ASSERT_TRUE(uplink_connected(d));
  // The span before the step: 8 s of publishing, so that the rows read before it cover the
  // 12 s the clock goes back by for the most part.
  std::this_thread::sleep_for(8s);
  ASSERT_GT(status(d)["uplink"]["acked"].get<std::int64_t>(), 2) << status(d).dump();
  set_shift(shift, -kStepBackS);
  ASSERT_TRUE(wait_for_text(d.dir() / "d.err", "wall clock stepped back", 10s)) << d.log();
  ASSERT_TRUE(wait_for_text(d.dir() / "d.err", "the clock is past the step", 40s)) << d.log();
  // Every stored sample up to 2 s before the newest has arrived, those stamped after the
  // step included.
  std::size_t missing = 0, stored_n = 0, after_step = 0;
  ASSERT_TRUE(wait_until(
      [&] {
        const auto stored = stored_samples(d);
        if (stored.empty()) return false;
        bool in_order = true;
        const auto got = first_arrivals(broker_, &in_order);
        std::set<std::int64_t> u;
        if (!got.empty()) u.insert(got.begin()->second.begin(), got.begin()->second.end());
        const std::int64_t newest = stored.back();
        missing = stored_n = 0;
        for (auto t : stored) {
          if (t >= newest - 2'000'000'000) continue;
          ++stored_n;
          missing += u.count(t) == 0;
        }
        return missing == 0;
      },
      30s))
      << missing << " of " << stored_n << " stored samples never arrived\n"
      << d.log();
  // The rows stored after the step: the log's step line names the time the streams were held
  // from; at 200 ms polling the 12 s of overlap hold about 60 samples stamped there twice over.
  const auto stored = stored_samples(d);
  std::multiset<std::int64_t> seconds;
  for (auto t : stored) seconds.insert(t / 1'000'000'000);
  for (auto s : std::set<std::int64_t>(seconds.begin(), seconds.end()))
    if (seconds.count(s) > 6) ++after_step;  // 5 a second normally; a stepped second has ~10
  std::fprintf(stderr, "uplink clock step: %zu stored samples checked, %zu seconds stamped twice\n",
               stored_n, after_step);
  EXPECT_GT(after_step, 5u) << "the step did not make rows stamped in already-read time";
  ASSERT_EQ(d.stop(), 0);
}

TEST_F(UplinkClockStep, SamplesStampedBehindTheCursorAfterAStepWhileStoppedAreSent) {
  TempDir shift_dir;
  const std::string shift = shift_dir / "shift";
  Daemon d(uplink_section(broker_), clock_shift_env(shift));
  ASSERT_TRUE(d.ready()) << d.log();
  ASSERT_TRUE(uplink_connected(d));
  // Publishing until the acknowledged cursor covers more than the step: then the rows of the
  // restarted daemon's first seconds are stamped behind it.
  const std::int64_t first = plumb::utc_ns();
  ASSERT_TRUE(wait_until(
      [&] {
        return status(d)["uplink"].value("cursor_utc_ns", std::int64_t{0}) >
               first + (kStepBackS / 2 + 2) * 1'000'000'000;
      },
      30s))
      << status(d).dump();
  ASSERT_EQ(d.stop(), 0);  // an orderly stop stores the cursor
  const std::int64_t cursor = stored_samples_cursor(d);
  const auto before = stored_samples(d);
  ASSERT_FALSE(before.empty());
  ASSERT_GT(cursor, before.front());
  // The step back, while plumbd is not running: at its start the clock is behind the cursor.
  set_shift(shift, -kStepBackS);
  ASSERT_TRUE(d.start()) << d.log();
  ASSERT_TRUE(wait_for_text(d.dir() / "d.err", "is behind the newest stored row", 10s)) << d.log();
  ASSERT_TRUE(wait_for_text(d.dir() / "d.err", "the clock is past the step", 40s)) << d.log();
  std::size_t missing = 0, checked = 0;
  ASSERT_TRUE(wait_until([&] { return all_stored_arrived(d, broker_, &missing, &checked); }, 30s))
      << missing << " of " << checked << " stored samples never arrived\n"
      << d.log();
  // The rows the restarted plumbd stamped behind the stored cursor: stored, and so (above)
  // arrived. At 200 ms polling, 12 s back from about 1 s after the stop: some 50.
  const std::set<std::int64_t> old(before.begin(), before.end());
  std::size_t behind = 0;
  for (auto t : stored_samples(d)) behind += old.count(t) == 0 && t <= cursor;
  EXPECT_GT(behind, 10u) << "the restart did not stamp rows behind the cursor";
  std::fprintf(stderr, "uplink step while stopped: %zu samples stamped behind the cursor\n",
               behind);
  ASSERT_EQ(d.stop(), 0);
}

}  // namespace
