// SPDX-License-Identifier: Apache-2.0
// Tests of plumbd's configuration loader: the embedded default and every error class.
#include "plumb/config/config.hpp"

#include <gtest/gtest.h>
#include <stdlib.h>

#include <fstream>
#include <string>

#include "config_fixture.hpp"

namespace {

using plumb::config::parse;

using plumb::config::test::base_with;
using plumb::config::test::errors_of;
using plumb::config::test::kBase;

TEST(Config, EmbeddedDefaultIsValidAndComplete) {
  unsetenv("PLUMB_BUS_DIR");
  unsetenv("STATE_DIRECTORY");
  auto r = parse(plumb::config::embedded_default(), "<embedded default>");
  ASSERT_TRUE(r) << r.error().message();
  EXPECT_EQ(r->levels.size(), 3u);
  EXPECT_EQ(r->buses.size(), 2u);
  EXPECT_EQ(r->sensors.size(), 4u);
  EXPECT_EQ(r->buses[0].options.serial.device, "/dev/plumb/bus0");
  EXPECT_EQ(r->storage.path, "/var/lib/plumb/plumb.db");
  EXPECT_EQ(r->socket.mode, 0660u);
  EXPECT_DOUBLE_EQ(r->tower.x_azimuth_deg, 30.0);
  // WitMotion mapping of the example: X = -dev_y, Y = -dev_x.
  const auto& wit = r->sensors[0];
  EXPECT_TRUE(wit.x.from_device_y);
  EXPECT_TRUE(wit.x.negate);
  EXPECT_FALSE(wit.y.from_device_y);
  EXPECT_EQ(wit.resolved_address, 0x50);
  EXPECT_EQ(r->sensors[1].resolved_address, 2);
  EXPECT_EQ(r->sensors[3].id, "L3-bewis");
  EXPECT_EQ(r->sensors[3].resolved_address, 1);
  EXPECT_DOUBLE_EQ(r->sensors[3].nominal_yaw_deg, 180.0);
}

TEST(Config, EnvironmentExpansion) {
  setenv("PLUMB_BUS_DIR", "/tmp/sim", 1);
  auto r = parse(plumb::config::embedded_default(), "<embedded default>");
  ASSERT_TRUE(r) << r.error().message();
  EXPECT_EQ(r->buses[1].options.serial.device, "/tmp/sim/bus1");
  unsetenv("PLUMB_BUS_DIR");

  const std::string text = base_with("/dev/ttyUSB0", "${PLUMB_SURELY_UNSET_VAR}/x");
  EXPECT_EQ(errors_of(text),
            "t.toml:14: key 'bus[0].device': environment variable PLUMB_SURELY_UNSET_VAR is "
            "not set (write ${PLUMB_SURELY_UNSET_VAR:-default})");
}

TEST(Config, MinimalFileAppliesDefaults) {
  std::string text = kBase;
  text.erase(text.find("address = 1\n"), 12);  // the preset's default address (1) applies
  auto r = parse(text, "t.toml");
  ASSERT_TRUE(r) << r.error().message();
  EXPECT_EQ(r->sensors[0].poll_interval_ms, 1000);
  EXPECT_FALSE(r->sensors[0].x.from_device_y);
  EXPECT_TRUE(r->sensors[0].y.from_device_y);
  EXPECT_EQ(r->sensors[0].type, plumb::config::SensorType::asin);
  EXPECT_EQ(r->sensors[0].driver.address, -1);
  EXPECT_EQ(r->sensors[0].resolved_address, 1);
}

TEST(Config, UnknownKeysNameFileLineAndKey) {
  EXPECT_EQ(errors_of(kBase + "colour = \"red\"\n"),
            "t.toml:23: key 'sensor[0].colour': unknown key");
  EXPECT_EQ(errors_of("bogus = 1\n" + kBase), "t.toml:1: key 'bogus': unknown key");
}

TEST(Config, WrongTypesAndRanges) {
  EXPECT_EQ(errors_of(kBase + "poll_interval_ms = \"fast\"\n"),
            "t.toml:23: key 'sensor[0].poll_interval_ms': expected an integer in [10, "
            "3600000], got a string");
  EXPECT_EQ(errors_of(kBase + "poll_interval_ms = 1\n"),
            "t.toml:23: key 'sensor[0].poll_interval_ms': expected an integer in [10, "
            "3600000], got 1");
  EXPECT_EQ(errors_of(kBase + "x = \"dev_z\"\n"),
            "t.toml:23: key 'sensor[0].x': expected +dev_x, -dev_x, +dev_y or -dev_y, got "
            "'dev_z'");
  EXPECT_EQ(errors_of(kBase + "x = \"-dev_y\"\n"),
            "t.toml:23: key 'sensor[0].y': x and y map the same device axis");
  const std::string text = base_with("\"modbus-rtu\"", "\"rs232\"");
  EXPECT_EQ(errors_of(text),
            "t.toml:13: key 'bus[0].protocol': expected one of modbus-rtu, bcd, canopen, "
            "j1939, got 'rs232'");
}

TEST(Config, MissingRequiredKeys) {
  const std::string text = base_with("height_m = 50\n", "");
  EXPECT_EQ(errors_of(text),
            "t.toml:2: key 'tower.height_m': missing; expected a number in [0, 2000]");
}

TEST(Config, UnknownDriverListsTheValidOnes) {
  const std::string text = base_with("jingyan-tll90s", "acme-tilt");
  const std::string e = errors_of(text);
  EXPECT_NE(e.find("t.toml:21: key 'sensor[0].driver': unknown driver 'acme-tilt'"),
            std::string::npos)
      << e;
  EXPECT_NE(e.find("witmotion-wt901c-485"), std::string::npos) << e;
  EXPECT_NE(e.find("bewis-lis344"), std::string::npos) << e;
}

TEST(Config, BadDriverOptionIsReportedAtTheSensor) {
  const std::string e = errors_of(kBase + "[sensor.options]\nword_order = \"XYZW\"\n");
  // Issue 13: at the option itself (line 24), not at the sensor's driver key.
  EXPECT_NE(e.find("t.toml:24: key 'sensor[0].options.word_order': option word_order"),
            std::string::npos)
      << e;
}

TEST(Config, CrossChecks) {
  // A sensor on an undefined bus.
  const std::string text = base_with("bus = \"b0\"", "bus = \"b9\"");
  EXPECT_EQ(errors_of(text),
            "t.toml:19: key 'sensor[0].bus': sensor 's1' is on bus 'b9', which is not defined");

  // Two sensors with one address on one bus.
  const std::string twin = R"(
[[sensor]]
id = "s2"
bus = "b0"
level = "L1"
driver = "jingyan-tll90s"
address = 1
)";
  EXPECT_EQ(errors_of(kBase + twin),
            "t.toml:29: key 'sensor[1].address': sensors 's1' and 's2' both use address 1 on "
            "bus 'b0'");
  // The first sensor's address misspelt: it has the driver's default address (1) now, but
  // that is not what the file meant, so the misspelling is the only error.
  auto misspelt = parse(base_with("address = 1", "adress = 1") + twin, "t.toml");
  ASSERT_FALSE(misspelt);
  ASSERT_EQ(misspelt.error().problems.size(), 1u) << misspelt.error().message();
  EXPECT_EQ(misspelt.error().problems[0],
            "t.toml:22: key 'sensor[0].adress': unknown key; did you mean 'address'?");

  // A Bewis driver on a Modbus bus.
  std::string bcd = kBase;
  bcd.replace(bcd.find("jingyan-tll90s"), 14, "bewis-lis344");
  EXPECT_EQ(errors_of(bcd),
            "t.toml:21: key 'sensor[0].driver': driver 'bewis-lis344' speaks bcd, but bus 'b0' "
            "is modbus-rtu");

  // A poll interval the bus cannot serve: 9600 baud, ~65 ms per transaction, 20 ms interval.
  const std::string e = errors_of(kBase + "poll_interval_ms = 20\n");
  EXPECT_NE(e.find("t.toml:15: key 'bus[0].baud': bus 'b0' cannot serve its sensors' poll "
                   "intervals"),
            std::string::npos)
      << e;
  // The same interval is fine at 115200 baud with a short turnaround.
  std::string fast = kBase;
  fast.replace(fast.find("baud = 9600"), 11, "baud = 115200\nturnaround_ms = 5");
  EXPECT_EQ(errors_of(fast + "poll_interval_ms = 20\n"), "<no error>");
}

TEST(Config, ReportsEveryProblemAtOnce) {
  auto r = parse(kBase + "poll_interval_ms = \"x\"\ncolour = 1\n", "t.toml");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().problems.size(), 2u);
}

TEST(Config, SyntaxErrorsAndMissingFiles) {
  const std::string e = errors_of("[tower\nid = 1\n");
  EXPECT_EQ(e.rfind("t.toml:1: TOML syntax error: ", 0), 0u) << e;
  auto r = plumb::config::load_file("/nonexistent/plumbd.toml");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().message(),
            "/nonexistent/plumbd.toml: cannot open: No such file or directory");
}

TEST(Config, LoadsTheShippedExampleFile) {
  auto r = plumb::config::load_file(std::string(PLUMB_SOURCE_DIR) + "/config/plumbd.example.toml");
  ASSERT_TRUE(r) << r.error().message();
  EXPECT_EQ(r->source.substr(r->source.size() - 19), "plumbd.example.toml");
}

TEST(Config, TransactionEstimateFollowsTheModbusTiming) {
  auto r = parse(kBase, "t.toml");
  ASSERT_TRUE(r);
  // 9600 8N1: 10 bits per char = 1.0417 ms; 21 bytes + 2 x 3.5 chars = 28 chars, + 20 ms.
  EXPECT_NEAR(plumb::config::estimated_transaction_ms(r->buses[0]), 28.0 * 10.0 / 9.6 + 20.0, 1e-9);
}

}  // namespace

namespace {

// [socket] connection limits (issue 17): defaults, values, ranges, and a reservation that
// would leave the read group no slot.
TEST(Config, SocketConnectionLimits) {
  auto d = parse(kBase, "t.toml");
  ASSERT_TRUE(d) << d.error().message();
  EXPECT_EQ(d->socket.reserved_admin_clients, 8);
  EXPECT_EQ(d->socket.max_clients_per_uid, 16);
  EXPECT_EQ(d->socket.idle_timeout_s, 600);
  auto r = parse(kBase +
                     "[socket]\nmax_clients = 10\nreserved_admin_clients = 3\n"
                     "max_clients_per_uid = 4\nidle_timeout_s = 0\n",
                 "t.toml");
  ASSERT_TRUE(r) << r.error().message();
  EXPECT_EQ(r->socket.reserved_admin_clients, 3);
  EXPECT_EQ(r->socket.max_clients_per_uid, 4);
  EXPECT_EQ(r->socket.idle_timeout_s, 0);
  EXPECT_EQ(errors_of(kBase + "[socket]\nmax_clients = 4\nreserved_admin_clients = 4\n"),
            "t.toml:25: key 'socket.reserved_admin_clients': 4 reserved of 4 max_clients "
            "leaves none for the read group; expected fewer than max_clients");
  EXPECT_EQ(errors_of(kBase + "[socket]\nmax_clients_per_uid = 0\n"),
            "t.toml:24: key 'socket.max_clients_per_uid': expected an integer in [1, 1024], got 0");
  EXPECT_EQ(errors_of(kBase + "[socket]\nidle_timeout_s = -1\n"),
            "t.toml:24: key 'socket.idle_timeout_s': expected an integer in [0, 86400], got -1");
}

}  // namespace
