// SPDX-License-Identifier: Apache-2.0
// The uplink after a step of the wall clock back (uplink_service.hpp; docs/uplink.md "Clock
// steps"). Rows are read in key order (utc_ns, then sensor or id) after each stream's read
// position; rows stamped after a step back sort before keys already read, so without this
// they would be stored and never sent. The streams are held (StreamTracker::hold_for_step):
// the cursor goes back to just before the step's new time and is stored there, and once the
// clock has passed what was read before the step the streams resume from it, sending again
// what came after (duplicates by key, which the contract allows). The same hold is taken at
// start when the clock is behind the newest stored row (a step back while plumbd was not
// running, e.g. a gateway without a real-time clock booting before NTP).
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <optional>

#include "plumb/storage/outbox.hpp"
#include "plumb/time.hpp"
#include "uplink_service.hpp"

namespace plumb::daemon {

using uplink::Key;

std::int64_t UplinkService::step_margin_ns() const {
  // Rows stamped since a step are at or after its new time less the time it took to be seen
  // (at most a timer period) and the bus threads' drain (the settle window), plus 1 s.
  return cfg_.read_interval_ms * kNsPerMs + cfg_.settle_ms * kNsPerMs + kNsPerS;
}

void UplinkService::hold_if_clock_behind_store(storage::Reader& r) {
  std::optional<std::int64_t> newest;
  if (auto s = storage::newest_sample_key(r); s && *s) newest = (*s)->utc_ns;
  if (auto t = storage::newest_tower_key(r, tower_id_); t && *t)
    newest = std::max(newest.value_or((*t)->utc_ns), (*t)->utc_ns);
  const std::int64_t now = utc_ns();
  // Without a step back every row stored before this start is stamped before now.
  if (!newest || *newest <= now) return;
  const std::int64_t margin_ns = step_margin_ns();
  const Key back = Key::end_of(now - margin_ns);
  step_resume_utc_ns_ = *newest + margin_ns;
  // Events are keyed by their id, which a clock step does not reorder.
  trackers_[kSamples].hold_for_step(back);
  trackers_[kTower].hold_for_step(back);
  save_cursors(true);
  spdlog::warn(
      "uplink {}: the wall clock ({}) is behind the newest stored row ({}), {:.3f} s: stepped "
      "back while plumbd was stopped; samples and tower values held from {} until the clock "
      "passes {}, then sent again from there",
      cfg_.name, storage::format_utc_ns(now), storage::format_utc_ns(*newest),
      static_cast<double>(*newest - now) * 1e-9, storage::format_utc_ns(back.utc_ns),
      storage::format_utc_ns(*step_resume_utc_ns_));
}

void UplinkService::check_clock_step() {
  if (auto step = clock_watch_.check(); step && step->step_ns < 0) {
    const std::int64_t margin_ns = step_margin_ns();
    const Key back = Key::end_of(step->after.utc_ns - margin_ns);
    // What was read before the step is stamped at most the old clock's now (plus margin).
    const std::int64_t resume = step->after.utc_ns - step->step_ns + margin_ns;
    step_resume_utc_ns_ = std::max(step_resume_utc_ns_.value_or(resume), resume);
    for (auto& t : trackers_) t.hold_for_step(back);
    save_cursors(true);
    const std::string detail = fmt::format(
        "wall clock stepped back {:.3f} s: streams held from {} until the clock passes {}, "
        "then sent again from there",
        static_cast<double>(-step->step_ns) * 1e-9, storage::format_utc_ns(back.utc_ns),
        storage::format_utc_ns(*step_resume_utc_ns_));
    spdlog::warn("uplink {}: {}", cfg_.name, detail);
  }
  if (!step_resume_utc_ns_ || utc_ns() <= *step_resume_utc_ns_) return;
  step_resume_utc_ns_.reset();
  if (state_ != State::connected) {
    // Not connected: the next connection starts from the held cursor.
    for (auto& t : trackers_)
      if (t.held()) t.resume(t.cursor());
    return;
  }
  if (auto r = storage::Reader::open(db_path_)) {
    const std::optional<Key> heads[] = {samples_head(*r), tower_head(*r), events_head(*r)};
    for (std::size_t i = 0; i < kStreams; ++i)
      if (trackers_[i].held()) trackers_[i].resume(heads[i].value_or(trackers_[i].cursor()));
    spdlog::info("uplink {}: the clock is past the step; sending again from the held cursor",
                 cfg_.name);
    count_backlog(*r);
  } else {
    step_resume_utc_ns_ = utc_ns();  // tried again at the next tick
    spdlog::warn("uplink {}: database: {}", cfg_.name, r.error().message);
  }
}

}  // namespace plumb::daemon
