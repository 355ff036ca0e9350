// SPDX-License-Identifier: Apache-2.0
// The real plumbd with its wall clock stepped by an LD_PRELOAD shim (clock_shift_shim.cpp;
// issue 17, item 5): `watch` goes on streaming across a step back of one day (it went
// silent for as long as the step before), each step is an event of kind clock_step with its
// size, `history` over both sides of the step answers, and no sample is lost to the
// (sensor, utc_ns) key (docs/storage.md "Clock steps").
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>

#include "daemon_fixture.hpp"
#include "plumb/storage/reader.hpp"
#include "plumb/time.hpp"

namespace {

using json = nlohmann::json;
using plumb::testing::connect_to;
using plumb::testing::Daemon;
using plumb::testing::read_line;
using namespace std::chrono_literals;

constexpr std::int64_t kDayNs = 86'400LL * plumb::kNsPerS;

// Writes the shift atomically (rename), so the shim never reads half a number.
void set_shift(const std::string& path, long seconds) {
  const std::string tmp = path + ".tmp";
  std::ofstream(tmp) << seconds << "\n";
  std::rename(tmp.c_str(), path.c_str());
}

// Watch readings received on fd within `window`.
int readings_within(int fd, std::chrono::milliseconds window) {
  int n = 0;
  const auto end = std::chrono::steady_clock::now() + window;
  std::string buf;
  while (std::chrono::steady_clock::now() < end) {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 100) <= 0) continue;
    char b[65536];
    const ssize_t r = ::recv(fd, b, sizeof b, 0);
    if (r <= 0) break;
    buf.append(b, static_cast<std::size_t>(r));
    for (auto nl = buf.find('\n'); nl != std::string::npos; nl = buf.find('\n')) {
      if (buf.compare(0, nl, "") != 0 && buf.substr(0, nl).find("\"reading\"") != std::string::npos)
        ++n;
      buf.erase(0, nl + 1);
    }
  }
  return n;
}

// clock_step events stored or served (item 9) so far.
std::vector<json> clock_steps(const std::string& socket) {
  auto r = plumb::testing::request(socket, "events",
                                   {{"from_utc_ns", 0},
                                    {"to_utc_ns", std::numeric_limits<std::int64_t>::max() / 2},
                                    {"kinds", {"clock_step"}}},
                                   5s);
  std::vector<json> out;
  if (!r || !r->value("ok", false)) {
    static bool said = false;  // once, not on every retry
    if (!said) ADD_FAILURE() << "events: " << (r ? r->dump() : std::string("no reply"));
    said = true;
    return out;
  }
  for (const auto& e : (*r)["result"]["events"]) out.push_back(e);
  return out;
}

TEST(ClockStep, WatchHistoryAndEventsAcrossAStepBackOfOneDay) {
  plumb::testing::TempDir shift_dir;
  const std::string shift = shift_dir / "shift";
  set_shift(shift, 0);
  Daemon d("", {{"LD_PRELOAD", PLUMB_CLOCK_SHIFT_SHIM},
                {"PLUMB_CLOCK_SHIFT_FILE", shift},
                // An ASan build of plumbd accepts a preloaded library ahead of its runtime.
                {"ASAN_OPTIONS", "verify_asan_link_order=0"}});
  ASSERT_TRUE(d.ready()) << d.log();
  const int w = connect_to(d.socket(), false);
  ASSERT_GE(w, 0);
  const std::string req = R"({"id":"w","method":"watch"})"
                          "\n";
  ASSERT_EQ(::send(w, req.data(), req.size(), MSG_NOSIGNAL), static_cast<ssize_t>(req.size()));
  // 200 ms polling: about 10 readings in 2 s.
  EXPECT_GE(readings_within(w, 2s), 3) << d.log();

  const std::int64_t before_step_utc_ns = plumb::utc_ns();
  set_shift(shift, -86'400);
  EXPECT_GE(readings_within(w, 3s), 5) << "watch went silent after the clock stepped back\n"
                                       << d.log();
  // The step is an event, with its size and direction.
  std::vector<json> steps;
  for (int i = 0; i < 100 && steps.empty(); ++i) {
    steps = clock_steps(d.socket());
    if (steps.empty()) std::this_thread::sleep_for(100ms);
  }
  ASSERT_EQ(steps.size(), 1u) << d.log();
  EXPECT_NE(steps[0]["detail"].get<std::string>().find("stepped back by 86400."), std::string::npos)
      << steps[0].dump();
  EXPECT_LT(steps[0]["utc_ns"].get<std::int64_t>(), before_step_utc_ns - kDayNs / 2);

  // History over both sides answers, and has points on both sides (samples on the stepped
  // side are committed within the fixture's 1 s durability window: wait for them).
  int old_side = 0, stepped_side = 0;
  std::optional<json> h;
  for (int attempt = 0; attempt < 100 && stepped_side == 0; ++attempt) {
    if (attempt > 0) std::this_thread::sleep_for(100ms);
    h = plumb::testing::request(d.socket(), "history",
                                {{"sensor", "jy"},
                                 {"values", "raw"},
                                 {"from_utc_ns", before_step_utc_ns - 2 * kDayNs},
                                 {"to_utc_ns", before_step_utc_ns + kDayNs},
                                 {"points", 100000}},
                                10s);
    ASSERT_TRUE(h) << d.log();
    ASSERT_TRUE(h->value("ok", false)) << h->dump();
    old_side = stepped_side = 0;
    for (const auto& p : (*h)["result"]["points"]) {
      const auto t = p["utc_ns"].get<std::int64_t>();
      (t < before_step_utc_ns - kDayNs / 2 ? stepped_side : old_side) += p["count"].get<int>();
    }
  }
  EXPECT_GT(old_side, 0) << h->dump();
  EXPECT_GT(stepped_side, 0) << h->dump();

  // And forward again: a second event, watch still streams.
  set_shift(shift, 0);
  EXPECT_GE(readings_within(w, 2s), 3) << d.log();
  for (int i = 0; i < 100 && steps.size() < 2; ++i) {
    steps = clock_steps(d.socket());
    if (steps.size() < 2) std::this_thread::sleep_for(100ms);
  }
  ASSERT_EQ(steps.size(), 2u) << d.log();
  ::close(w);

  // No sample lost to the (sensor, utc_ns) key: every accepted sample is a stored row.
  ASSERT_EQ(d.stop(), 0) << d.log();
  const std::string log = d.log();
  const auto at = log.find("stopped: ");
  ASSERT_NE(at, std::string::npos) << log;
  unsigned long accepted = 0, committed = 0, buffered = 0;
  ASSERT_EQ(
      std::sscanf(log.c_str() + at, "stopped: %lu samples accepted, %lu committed, %lu buffered",
                  &accepted, &committed, &buffered),
      3)
      << log.substr(at, 120);
  auto reader = plumb::storage::Reader::open(d.dir() / "state/plumb.db");
  ASSERT_TRUE(reader) << reader.error().message;
  auto rows = reader->samples("jy", 0, std::numeric_limits<std::int64_t>::max());
  ASSERT_TRUE(rows) << rows.error().message;
  EXPECT_EQ(rows->size(), accepted);
  EXPECT_EQ(committed, accepted);
}

}  // namespace
