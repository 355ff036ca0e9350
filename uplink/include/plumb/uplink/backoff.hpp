// SPDX-License-Identifier: Apache-2.0
// When the uplink tries its broker again, and how fast the backlog goes out
// (docs/uplink.md "Reconnecting" and "Backlog"). Pure functions of the times given, so
// tests run hours of a refusing broker in virtual time.
#pragma once

#include <cstdint>

namespace plumb::uplink {

struct BackoffOptions {
  std::int64_t initial_ns = 1'000'000'000;        // first retry after a failure
  std::int64_t max_ns = 300'000'000'000;          // cap of the doubling
  std::int64_t auth_initial_ns = 60'000'000'000;  // first retry after refused credentials
  // A connection that lasted this long resets the doubling when it is lost.
  std::int64_t stable_ns = 60'000'000'000;
  // Each delay is spread over [d (1 - jitter), d] so that gateways that lost the same broker
  // do not all come back in the same second; 0 = exact doubling.
  double jitter = 0.2;
  std::uint64_t seed = 1;  // of the spread (the daemon uses its pid)
};

enum class Failure : std::uint8_t {
  network,  // no TCP/TLS connection, lost connection, no acknowledgement
  refused,  // CONNACK with an error other than credentials
  auth,     // CONNACK: bad user name or password / not authorised
};

class ReconnectBackoff {
 public:
  explicit ReconnectBackoff(BackoffOptions options = {}) : opt_(options) {}

  // An attempt (or a connection) failed at now_ns: returns the time of the next attempt.
  // Consecutive failures double the delay up to max_ns; credentials refused start at
  // auth_initial_ns (a wrong password does not fix itself within seconds).
  std::int64_t failed(std::int64_t now_ns, Failure why);
  // The broker accepted the connection at now_ns.
  void connected(std::int64_t now_ns) noexcept { connected_since_ns_ = now_ns; }
  // A connection accepted at connected() was lost at now_ns: a stable one resets the doubling.
  std::int64_t lost(std::int64_t now_ns);

  [[nodiscard]] std::int64_t next_attempt_ns() const noexcept { return next_attempt_ns_; }
  [[nodiscard]] int consecutive_failures() const noexcept { return failures_; }
  // The delay before jitter of the n-th consecutive failure (1-based).
  [[nodiscard]] std::int64_t nominal_delay_ns(int n, Failure why) const noexcept;

 private:
  BackoffOptions opt_;
  int failures_ = 0;
  std::int64_t next_attempt_ns_ = 0;
  std::int64_t connected_since_ns_ = -1;
  std::uint64_t draws_ = 0;
};

// Token bucket: at most rate_per_s messages per second on average, bursts up to burst.
class RateLimiter {
 public:
  RateLimiter(double rate_per_s, double burst) : rate_(rate_per_s), burst_(burst), tokens_(burst) {}
  // Messages that may go now (whole tokens), after refilling up to now_ns.
  [[nodiscard]] int available(std::int64_t now_ns);
  void take(int n) noexcept { tokens_ -= n; }
  // When the next whole token is there (now_ns if one is).
  [[nodiscard]] std::int64_t next_token_ns(std::int64_t now_ns) const noexcept;

 private:
  double rate_, burst_, tokens_;
  std::int64_t last_ns_ = -1;
};

}  // namespace plumb::uplink
