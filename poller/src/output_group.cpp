// SPDX-License-Identifier: Apache-2.0
// The output group: pollers that share one consumer's Wakeup notify it once per round.
#include <chrono>
#include <map>
#include <mutex>

#include "bus_poller_internal.hpp"

namespace plumb::poller::detail {
namespace {
using namespace std::chrono_literals;

// Pollers that tell one consumer about their output (the daemon's pipeline: every bus of a
// gateway shares its Wakeup) tell it once per round rather than once per bus: a poller that
// ends its burst while another poller of the group is still inside one leaves the notice to
// that one, so with the buses' schedules aligned (they start together) the consumer wakes
// once per cycle instead of once per bus (issue 12 "Wake-ups"). Output never waits for
// longer than kMaxOutputWait for a busy neighbour: any member announces it then, at its
// next transaction. A group of one poller is told at the end of each of its bursts.
constexpr Nanos kMaxOutputWait = 1000ms;

struct OutputGroup {
  int members = 0;
  int busy = 0;              // members inside a burst (awake)
  bool pending = false;      // output queued and not announced yet
  MonoTime pending_since{};  // when the oldest of it was queued
};
std::mutex g_output_mu;
std::map<const Wakeup*, OutputGroup> g_output_groups;

}  // namespace

void output_join(Wakeup* w) {
  std::lock_guard lock(g_output_mu);
  auto& g = g_output_groups[w];
  ++g.members;
  ++g.busy;
}

void output_leave(Wakeup* w) {
  {
    std::lock_guard lock(g_output_mu);
    // (The last member erases the group: its iterator is not touched after that.)
    if (auto it = g_output_groups.find(w); it != g_output_groups.end()) {
      if (--it->second.members == 0) {
        g_output_groups.erase(it);
      } else {
        --it->second.busy;
        it->second.pending = false;
      }
    }
  }
  w->notify();  // a stopping poller's last output, and the consumer may be stopping too
}

// Adds this poller's new output (if any) to the group's and says whether to notify now:
// at the end of a burst when no other member is inside one, or when output has waited for
// kMaxOutputWait. burst_end: the poller goes to sleep until a sensor is due.
bool output_note(Wakeup* w, bool new_output, bool burst_end, MonoTime now) {
  std::lock_guard lock(g_output_mu);
  auto& g = g_output_groups[w];
  if (burst_end) --g.busy;
  if (new_output && !g.pending) {
    g.pending = true;
    g.pending_since = now;
  }
  if (!g.pending || (g.busy > 0 && now - g.pending_since < kMaxOutputWait)) return false;
  g.pending = false;
  return true;
}

void output_awake(Wakeup* w) {
  std::lock_guard lock(g_output_mu);
  ++g_output_groups[w].busy;
}

}  // namespace plumb::poller::detail
