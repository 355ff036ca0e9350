// SPDX-License-Identifier: Apache-2.0
// ReconnectBackoff and RateLimiter (backoff.hpp).
#include "plumb/uplink/backoff.hpp"

#include <algorithm>
#include <cmath>

namespace plumb::uplink {
namespace {

// splitmix64 (Steele, Lea & Flood 2014): a well-mixed value per (seed, draw), so the spread
// is reproducible in tests and differs between gateways (seeds).
std::uint64_t mix(std::uint64_t x) noexcept {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

}  // namespace

Nanos ReconnectBackoff::nominal_delay(int n, Failure why) const noexcept {
  const Nanos first =
      why == Failure::auth ? std::max(opt_.initial, opt_.auth_initial) : opt_.initial;
  Nanos d = first;
  for (int i = 1; i < n && d < opt_.max; ++i) d *= 2;
  return std::min(d, std::max(opt_.max, first));
}

MonoTime ReconnectBackoff::failed(MonoTime now, Failure why) {
  connected_since_.reset();
  ++failures_;
  Nanos d = nominal_delay(failures_, why);
  if (opt_.jitter > 0) {
    const double u =
        static_cast<double>(mix(opt_.seed * 1'000'003ULL + draws_++) >> 11) * 0x1.0p-53;
    d -= Nanos(static_cast<std::int64_t>(static_cast<double>(d.count()) * opt_.jitter * u));
  }
  next_attempt_ = now + d;
  return next_attempt_;
}

MonoTime ReconnectBackoff::lost(MonoTime now) {
  if (connected_since_ && now - *connected_since_ >= opt_.stable) failures_ = 0;
  return failed(now, Failure::network);
}

int RateLimiter::available(MonoTime now) {
  if (last_ && now > *last_) {
    tokens_ =
        std::min(burst_, tokens_ + rate_ * std::chrono::duration<double>(now - *last_).count());
  }
  last_ = last_ ? std::max(*last_, now) : now;
  return static_cast<int>(std::floor(std::max(0.0, tokens_)));
}

MonoTime RateLimiter::next_token(MonoTime now) const noexcept {
  if (tokens_ >= 1.0 || rate_ <= 0) return now;
  return now + Nanos(static_cast<std::int64_t>(std::ceil((1.0 - tokens_) / rate_ * 1e9)));
}

}  // namespace plumb::uplink
