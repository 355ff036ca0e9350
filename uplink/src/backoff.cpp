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

std::int64_t ReconnectBackoff::nominal_delay_ns(int n, Failure why) const noexcept {
  const std::int64_t first =
      why == Failure::auth ? std::max(opt_.initial_ns, opt_.auth_initial_ns) : opt_.initial_ns;
  std::int64_t d = first;
  for (int i = 1; i < n && d < opt_.max_ns; ++i) d *= 2;
  return std::min(d, std::max(opt_.max_ns, first));
}

std::int64_t ReconnectBackoff::failed(std::int64_t now_ns, Failure why) {
  connected_since_ns_ = -1;
  ++failures_;
  std::int64_t d = nominal_delay_ns(failures_, why);
  if (opt_.jitter > 0) {
    const double u =
        static_cast<double>(mix(opt_.seed * 1'000'003ULL + draws_++) >> 11) * 0x1.0p-53;
    d -= static_cast<std::int64_t>(static_cast<double>(d) * opt_.jitter * u);
  }
  next_attempt_ns_ = now_ns + d;
  return next_attempt_ns_;
}

std::int64_t ReconnectBackoff::lost(std::int64_t now_ns) {
  if (connected_since_ns_ >= 0 && now_ns - connected_since_ns_ >= opt_.stable_ns) failures_ = 0;
  return failed(now_ns, Failure::network);
}

int RateLimiter::available(std::int64_t now_ns) {
  if (last_ns_ >= 0 && now_ns > last_ns_) {
    tokens_ = std::min(burst_, tokens_ + rate_ * static_cast<double>(now_ns - last_ns_) * 1e-9);
  }
  last_ns_ = std::max(last_ns_, now_ns);
  return static_cast<int>(std::floor(std::max(0.0, tokens_)));
}

std::int64_t RateLimiter::next_token_ns(std::int64_t now_ns) const noexcept {
  if (tokens_ >= 1.0 || rate_ <= 0) return now_ns;
  return now_ns + static_cast<std::int64_t>(std::ceil((1.0 - tokens_) / rate_ * 1e9));
}

}  // namespace plumb::uplink
