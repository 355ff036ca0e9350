// SPDX-License-Identifier: Apache-2.0
// The [uplink] section (docs/uplink.md "Configuration"): absent means off; TLS unless
// allow_insecure; never a password in the file; every error names its key and line.
#include "plumb/config/config.hpp"

#include <gtest/gtest.h>

#include <string>

namespace {

using namespace plumb;

std::string with_uplink(const std::string& uplink) {
  return std::string(config::embedded_default()) + "\n[uplink]\n" + uplink;
}

std::string problems(const std::string& text) {
  auto c = config::parse(text, "t.toml");
  if (c) return "";
  std::string all;
  for (const auto& p : c.error().problems) all += p + "\n";
  return all;
}

TEST(UplinkConfig, AbsentSectionIsNoUplink) {
  auto c = config::parse(config::embedded_default(), "default");
  ASSERT_TRUE(c);
  EXPECT_FALSE(c->uplink.enabled);
}

TEST(UplinkConfig, DefaultsWithTls) {
  auto c = config::parse(
      with_uplink("broker_host = \"mqtt.example.net\"\nca_file = \"/etc/ca.pem\"\n"), "t.toml");
  ASSERT_TRUE(c) << c.error().message();
  const auto& u = c->uplink;
  EXPECT_TRUE(u.enabled);
  EXPECT_TRUE(u.tls());
  EXPECT_EQ(u.port(), 8883);
  EXPECT_EQ(u.protocol, 5);
  EXPECT_FALSE(u.per_sample);
  EXPECT_EQ(u.publish_interval_s, 1800);
  EXPECT_EQ(u.client_id, "plumb-" + c->tower.id);
}

TEST(UplinkConfig, PlainTcpIsRefusedUnlessAllowed) {
  const auto p = problems(with_uplink("broker_host = \"10.0.0.2\"\n"));
  EXPECT_NE(p.find("uplink.ca_file"), std::string::npos) << p;
  EXPECT_NE(p.find("plain TCP is refused"), std::string::npos) << p;
  auto c =
      config::parse(with_uplink("broker_host = \"10.0.0.2\"\nallow_insecure = true\n"), "t.toml");
  ASSERT_TRUE(c);
  EXPECT_EQ(c->uplink.port(), 1883);
}

TEST(UplinkConfig, APasswordInTheFileIsRefusedWithItsLine) {
  const std::string text = with_uplink(
      "broker_host = \"h\"\nca_file = \"/ca\"\nusername = \"u\"\n"
      "password = \"secret\"\n");
  const auto p = problems(text);
  EXPECT_NE(p.find("key 'uplink.password'"), std::string::npos) << p;
  EXPECT_NE(p.find("password_file"), std::string::npos) << p;
  // The line: the last line of the text.
  int lines = 0;
  for (char ch : text) lines += ch == '\n';
  EXPECT_NE(p.find("t.toml:" + std::to_string(lines) + ":"), std::string::npos) << p;
}

TEST(UplinkConfig, BadValuesAndUnknownKeysNameTheKey) {
  const auto p = problems(with_uplink(
      "broker_host = \"h\"\nca_file = \"/ca\"\nprotocol = \"4\"\npublish = \"all\"\n"
      "cert_file = \"/c\"\nmax_inflight = 0\nbroker = \"x\"\npassword_file = \"/p\"\n"));
  for (const char* key : {"uplink.protocol", "uplink.publish", "uplink.key_file",
                          "uplink.max_inflight", "uplink.broker", "uplink.username"}) {
    EXPECT_NE(p.find(key), std::string::npos) << key << "\n" << p;
  }
}

TEST(UplinkConfig, DisabledSectionNeedsNothing) {
  auto c = config::parse(with_uplink("enabled = false\n"), "t.toml");
  ASSERT_TRUE(c) << c.error().message();
  EXPECT_FALSE(c->uplink.enabled);
}

}  // namespace
