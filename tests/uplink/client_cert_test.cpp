// SPDX-License-Identifier: Apache-2.0
// Issue 14 "TLS with a CA file and an optional client certificate and key" against the real
// mosquitto: on a listener with `require_certificate true`, plumbd with `cert_file` and
// `key_file` (a certificate the fixture's CA signed) connects and its messages are
// acknowledged; without them the TLS handshake fails, and the uplink says so in `status` and
// backs off (docs/uplink.md "TLS"). The password comes as a systemd credential
// (`password_credential`, $CREDENTIALS_DIRECTORY) here.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <map>
#include <string>

#include "broker_fixture.hpp"
#include "daemon_fixture.hpp"
#include "uplink_test_util.hpp"

namespace {

using namespace plumb::testing;
using namespace std::chrono_literals;
using namespace plumb::testing::uplink;  // uplink_test_util.hpp

// The [uplink] section for the certificate listener, with `extra` lines; the password as a
// systemd credential (password_credential: $CREDENTIALS_DIRECTORY/gateway.pw).
std::string cert_listener_section(const Broker& b, const std::string& extra) {
  std::string s = uplink_section(b, b.path("gateway.pw"), extra);
  const auto replace = [&](const std::string& from, const std::string& to) {
    s.replace(s.find(from), from.size(), to);
  };
  replace(fmt::format("broker_port = {}\n", b.port()),
          fmt::format("broker_port = {}\n", b.cert_port()));
  replace(fmt::format("password_file = \"{}\"\n", b.path("gateway.pw")),
          "password_credential = \"gateway.pw\"\n");
  return s;
}

// systemd's LoadCredential= directory: the broker's, which holds gateway.pw.
std::map<std::string, std::string> credentials(const Broker& b) {
  return {{"CREDENTIALS_DIRECTORY", b.path(".")}};
}

using UplinkClientCert = BrokerTest;

TEST_F(UplinkClientCert, ACertificateListenerTakesTheGatewayWithItsCertificateOnly) {
  {
    const std::string cert = fmt::format("cert_file = \"{}\"\nkey_file = \"{}\"\n",
                                         broker_.path("client.pem"), broker_.path("client.key"));
    Daemon d(cert_listener_section(broker_, cert), credentials(broker_));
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
  Daemon d(cert_listener_section(broker_, ""), credentials(broker_));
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
