// SPDX-License-Identifier: Apache-2.0
// When the uplink tries its broker again, and how fast the backlog goes out
// (docs/uplink.md "Reconnecting" and "Backlog"). Pure functions of the times given, so
// tests run hours of a refusing broker in virtual time.
#pragma once

#include <chrono>
#include <cstdint>
#include <optional>

#include "plumb/time.hpp"

namespace plumb::uplink {

struct BackoffOptions {
  Nanos initial = std::chrono::seconds(1);        // first retry after a failure
  Nanos max = std::chrono::seconds(300);          // cap of the doubling
  Nanos auth_initial = std::chrono::seconds(60);  // first retry after refused credentials
  // A connection that lasted this long resets the doubling when it is lost.
  Nanos stable = std::chrono::seconds(60);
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

  // An attempt (or a connection) failed at `now`: returns the time of the next attempt.
  // Consecutive failures double the delay up to max; credentials refused start at
  // auth_initial (a wrong password does not fix itself within seconds).
  MonoTime failed(MonoTime now, Failure why);
  // The broker accepted the connection at `now`.
  void connected(MonoTime now) noexcept { connected_since_ = now; }
  // A connection accepted at connected() was lost at `now`: a stable one resets the doubling.
  MonoTime lost(MonoTime now);

  [[nodiscard]] MonoTime next_attempt() const noexcept { return next_attempt_; }
  [[nodiscard]] int consecutive_failures() const noexcept { return failures_; }
  // The delay before jitter of the n-th consecutive failure (1-based).
  [[nodiscard]] Nanos nominal_delay(int n, Failure why) const noexcept;

 private:
  BackoffOptions opt_;
  int failures_ = 0;
  MonoTime next_attempt_{};
  std::optional<MonoTime> connected_since_;
  std::uint64_t draws_ = 0;
};

// Token bucket: at most rate_per_s messages per second on average, bursts up to burst.
class RateLimiter {
 public:
  RateLimiter(double rate_per_s, double burst) : rate_(rate_per_s), burst_(burst), tokens_(burst) {}
  // Messages that may go now (whole tokens), after refilling up to `now`.
  [[nodiscard]] int available(MonoTime now);
  void take(int n) noexcept { tokens_ -= n; }
  // When the next whole token is there (`now` if one is).
  [[nodiscard]] MonoTime next_token(MonoTime now) const noexcept;

 private:
  double rate_, burst_, tokens_;
  std::optional<MonoTime> last_;
};

}  // namespace plumb::uplink
