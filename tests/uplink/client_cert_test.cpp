// SPDX-License-Identifier: Apache-2.0
// Issue 14 "TLS with a CA file and an optional client certificate and key" against the real
// mosquitto: on a listener with `require_certificate true`, plumbd with `cert_file` and
// `key_file` (a certificate the fixture's CA signed) connects and its messages are
// acknowledged; without them the TLS handshake fails, and the uplink says so in `status` and
// backs off (docs/uplink.md "TLS").
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <string>

#include "broker_fixture.hpp"
#include "daemon_fixture.hpp"
#include "uplink_test_util.hpp"

namespace {

using namespace plumb::testing;
using namespace std::chrono_literals;
using namespace plumb::testing::uplink;  // uplink_test_util.hpp

// The [uplink] section for the certificate listener, with `extra` lines.
std::string cert_listener_section(const Broker& b, const std::string& extra) {
  std::string s = uplink_section(b, b.path("gateway.pw"), extra);
  const std::string from = fmt::format("broker_port = {}\n", b.port());
  s.replace(s.find(from), from.size(), fmt::format("broker_port = {}\n", b.cert_port()));
  return s;
}

using UplinkClientCert = BrokerTest;

TEST_F(UplinkClientCert, ACertificateListenerTakesTheGatewayWithItsCertificateOnly) {
  {
    Daemon d(cert_listener_section(
        broker_, fmt::format("cert_file = \"{}\"\nkey_file = \"{}\"\n", broker_.path("client.pem"),
                             broker_.path("client.key"))));
    ASSERT_TRUE(d.ready()) << d.log();
    ASSERT_TRUE(wait_until(
        [&] {
          const auto u = status(d)["uplink"];
          return u["state"] == "connected" && u.value("acked", std::int64_t{0}) >= 3;
        },
        20s))
        << status(d).dump() << d.log();
    ASSERT_EQ(d.stop(), 0);
  }
  EXPECT_FALSE(received_samples(broker_).empty());
  Daemon d(cert_listener_section(broker_, ""));
  ASSERT_TRUE(d.ready()) << d.log();
  ASSERT_TRUE(wait_until(
      [&] {
        const auto u = status(d)["uplink"];
        return u["state"] == "backoff" && !u.value("last_error", std::string()).empty() &&
               u.value("connects", std::int64_t{0}) == 0;
      },
      20s))
      << status(d).dump() << d.log();
  const auto u = status(d)["uplink"];
  EXPECT_GT(u["next_attempt_utc_ns"].get<std::int64_t>(), 0) << u.dump();
  EXPECT_NE(broker_.log().find("certificate"), std::string::npos) << broker_.log();
}

}  // namespace
