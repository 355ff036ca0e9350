// SPDX-License-Identifier: Apache-2.0
// Unit tests of the socket protocol's pure functions: request parsing, validation, error
// codes, calibration documents and reply framing (protocol.hpp, docs/protocol.md).
#include "plumb/daemon/protocol.hpp"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>

#include "plumb/daemon/peer_auth.hpp"
#include "plumb/daemon/pipeline.hpp"

namespace {

using namespace plumb::daemon;
using namespace plumb::daemon::protocol;
using json = nlohmann::json;

constexpr std::int64_t kNow = 1'800'000'000'000'000'000;

ErrorCode code_of(const std::string& line) {
  auto r = parse_request(line, kNow);
  EXPECT_FALSE(r) << line;
  return r ? ErrorCode::internal : r.error().code;
}

TEST(SocketProtocol, ParsesEveryMethodName) {
  for (const char* m : {"status", "sensors", "latest", "tower", "calib.show", "calib.history",
                        "reload", "watch", "events"}) {
    auto r = parse_request(json{{"method", m}}.dump(), kNow);
    ASSERT_TRUE(r) << m << ": " << r.error().message;
    EXPECT_STREQ(to_string(r->method), m);
  }
  EXPECT_EQ(access_of(Method::calib_apply), Access::change);
  EXPECT_EQ(access_of(Method::calib_rollback), Access::change);
  EXPECT_EQ(access_of(Method::reload), Access::change);
  EXPECT_EQ(access_of(Method::history), Access::read);
}

// Issue 13: a misspelt kind is named, and the valid ones listed (the last appended too).
TEST(SocketProtocol, UnknownEventKindIsNamedWithTheValidOnes) {
  auto r = parse_request(R"({"method":"events","params":{"kinds":["reload","relaod"]}})", kNow);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::invalid_params);
  const std::string& m = r.error().message;
  EXPECT_NE(m.find("unknown event kind 'relaod'"), std::string::npos) << m;
  for (const char* k : {"sensor_state", "reload", "calibration_change", "power_cycle", "boot"}) {
    EXPECT_NE(m.find(k), std::string::npos) << k << " missing from: " << m;
  }
  auto n = parse_request(R"({"method":"events","params":{"kinds":[3]}})", kNow);
  ASSERT_FALSE(n);
  EXPECT_NE(n.error().message.find("valid kinds: sensor_state, "), std::string::npos)
      << n.error().message;
  auto boot = parse_request(R"({"method":"events","params":{"kinds":["boot"]}})", kNow);
  EXPECT_TRUE(boot) << boot.error().message;
}

TEST(SocketProtocol, ErrorCodes) {
  EXPECT_EQ(code_of("{"), ErrorCode::parse_error);
  EXPECT_EQ(code_of(""), ErrorCode::parse_error);
  EXPECT_EQ(code_of("[]"), ErrorCode::invalid_request);
  EXPECT_EQ(code_of("{}"), ErrorCode::invalid_request);
  EXPECT_EQ(code_of(R"({"method":3})"), ErrorCode::invalid_request);
  EXPECT_EQ(code_of(R"({"method":"status","id":[1]})"), ErrorCode::invalid_request);
  EXPECT_EQ(code_of(R"({"method":"status","params":[1]})"), ErrorCode::invalid_request);
  EXPECT_EQ(code_of(R"({"method":"bogus"})"), ErrorCode::unknown_method);
  EXPECT_EQ(code_of(R"({"method":"status","v":2})"), ErrorCode::unsupported_version);
  EXPECT_EQ(code_of(R"({"method":"history"})"), ErrorCode::invalid_params);
  EXPECT_EQ(code_of(R"({"method":"history","params":{"sensor":"a b"}})"), ErrorCode::invalid_params);
  EXPECT_EQ(code_of(R"({"method":"history","params":{"sensor":"s","points":0}})"),
            ErrorCode::invalid_params);
  EXPECT_EQ(code_of(R"({"method":"history","params":{"sensor":"s","points":1.5}})"),
            ErrorCode::invalid_params);
  EXPECT_EQ(code_of(R"({"method":"history","params":{"sensor":"s","from_utc_ns":5,"to_utc_ns":5}})"),
            ErrorCode::invalid_params);
  EXPECT_EQ(code_of(R"({"method":"history","params":{"sensor":"s","values":"cooked"}})"),
            ErrorCode::invalid_params);
  EXPECT_EQ(code_of(R"({"method":"events","params":{"kinds":["nope"]}})"), ErrorCode::invalid_params);
  {
    auto ev = parse_request(R"({"method":"events","params":{"kinds":["access_denied"]}})", kNow);
    ASSERT_TRUE(ev) << ev.error().message;
    EXPECT_EQ(ev->kinds, std::vector<std::string>{"access_denied"});
  }
  EXPECT_EQ(code_of(R"({"method":"calib.apply","params":{"sensor":"s"}})"), ErrorCode::invalid_params);
  EXPECT_EQ(code_of(R"({"method":"calib.rollback"})"), ErrorCode::invalid_params);
  EXPECT_EQ(code_of(std::string(kMaxRequestBytes + 1, ' ')), ErrorCode::request_too_large);
}

TEST(SocketProtocol, IdIsEchoedEvenOnErrors) {
  std::string id;
  auto r = parse_request(R"({"id":"abc","method":"bogus"})", kNow, &id);
  ASSERT_FALSE(r);
  EXPECT_EQ(id, "\"abc\"");
  const auto line = error_reply(id, r.error().code, r.error().message);
  ASSERT_EQ(line.back(), '\n');
  const auto j = json::parse(line);
  EXPECT_EQ(j["v"], kProtocolVersion);
  EXPECT_EQ(j["id"], "abc");
  EXPECT_EQ(j["ok"], false);
  EXPECT_EQ(j["error"]["code"], 3);
  EXPECT_EQ(j["error"]["name"], "unknown_method");
  const auto ok = json::parse(ok_reply("7", R"({"a":1})"));
  EXPECT_EQ(ok["v"], 1);
  EXPECT_EQ(ok["id"], 7);
  EXPECT_EQ(ok["result"]["a"], 1);
}

TEST(SocketProtocol, HistoryDefaults) {
  auto r = parse_request(R"({"method":"history","params":{"sensor":"L1-wit"}})", kNow);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->to_utc_ns, kNow);
  EXPECT_EQ(r->from_utc_ns, kNow - 86'400LL * 1'000'000'000);
  EXPECT_EQ(r->points, kDefaultHistoryPoints);
  EXPECT_EQ(r->values, HistoryValues::corrected);
  auto raw = parse_request(
      R"({"method":"history","params":{"sensor":"s","values":"raw","points":10,"from_utc_ns":1,"to_utc_ns":2}})",
      kNow);
  ASSERT_TRUE(raw);
  EXPECT_EQ(raw->values, HistoryValues::raw);
  EXPECT_EQ(raw->points, 10);
}

// The shape of `plumbctl calib solve --json` (calib_cmd.cpp's report_json).
json solve_doc(bool yaw_estimable) {
  return {{"file", "t.csv"},
          {"sessions", 10},
          {"additive",
           {{"pitch", {{"mean_deg", 0.0978}, {"se_deg", 0.01}}},
            {"roll", {{"mean_deg", -0.2199}, {"se_deg", 0.02}}}}},
          {"mounting",
           {{"yaw_estimable", yaw_estimable},
            {"yaw_deg", yaw_estimable ? json(1.5) : json(nullptr)},
            {"offset_x_deg", -0.09},
            {"offset_y_deg", -0.21},
            {"offset_pitch_se_deg", 0.01},
            {"offset_roll_se_deg", 0.01}}},
          {"recommended", yaw_estimable ? "mounting" : "additive"}};
}

TEST(SocketProtocol, CalibSolveDocumentBecomesAStorableCalibration) {
  auto c = calibration_from_document(solve_doc(false).dump(), "L1", "");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_EQ(c->model, "additive");
  EXPECT_EQ(c->sensor_id, "L1");
  auto active = from_stored(*c);
  ASSERT_TRUE(active) << active.error().message;
  EXPECT_DOUBLE_EQ(active->calibration.pitch_correction_deg, 0.0978);
  EXPECT_DOUBLE_EQ(active->calibration.roll_correction_deg, -0.2199);

  auto m = calibration_from_document(solve_doc(true).dump(), "L1", "");
  ASSERT_TRUE(m);
  EXPECT_EQ(m->model, "mounting");
  auto am = from_stored(*m);
  ASSERT_TRUE(am) << am.error().message;
  EXPECT_DOUBLE_EQ(am->calibration.yaw_deg, 1.5);

  auto refused = calibration_from_document(solve_doc(false).dump(), "L1", "mounting");
  ASSERT_FALSE(refused);
  EXPECT_EQ(refused.error().code, ErrorCode::calibration_rejected);
}

TEST(SocketProtocol, ExportedCalibrationDocuments) {
  const json one = {{"model", "additive"},
                    {"parameters", json::array({{{"name", "pitch_correction_deg"}, {"value", 0.1}},
                                                {{"name", "roll_correction_deg"}, {"value", -0.2}}})}};
  auto c = calibration_from_document(one.dump(), "L1", "");
  ASSERT_TRUE(c);
  EXPECT_TRUE(from_stored(*c));
  const json obj = {{"model", "additive"},
                    {"parameters", {{"pitch_correction_deg", 0.1}, {"roll_correction_deg", -0.2}}}};
  EXPECT_TRUE(calibration_from_document(obj.dump(), "L1", ""));
  json exported = {{"format", "plumb-calibrations"},
                   {"calibrations", json::array({one, one})}};
  exported["calibrations"][0]["sensor"] = "L1";
  exported["calibrations"][1]["sensor"] = "L2";
  EXPECT_TRUE(calibration_from_document(exported.dump(), "L1", ""));
  EXPECT_FALSE(calibration_from_document(exported.dump(), "L3", ""));
  EXPECT_FALSE(calibration_from_document(R"({"model":"additive","parameters":{"p":"x"}})", "L1", ""));
  EXPECT_FALSE(calibration_from_document(R"({"hello":1})", "L1", ""));
  // No "parameters" at all (was a const operator[] on a missing key: undefined behaviour).
  auto none = calibration_from_document(R"({"model":"additive"})", "L1", "");
  ASSERT_FALSE(none);
  EXPECT_EQ(none.error().code, ErrorCode::calibration_rejected);
  EXPECT_FALSE(calibration_from_document("not json", "L1", ""));
}

TEST(SocketProtocol, AccessFromCredentials) {
  AccessGroups g;
  g.read_gid = 100;
  g.admin_gid = 200;
  PeerCredentials root;
  EXPECT_EQ(access_for(root, g), PeerAccess::change);
  PeerCredentials reader{1, 1000, 1000, {5, 100}};
  EXPECT_EQ(access_for(reader, g), PeerAccess::read);
  PeerCredentials admin{1, 1001, 200, {}};
  EXPECT_EQ(access_for(admin, g), PeerAccess::change);
  PeerCredentials nobody{1, 1002, 1002, {5}};
  EXPECT_EQ(access_for(nobody, g), PeerAccess::none);
  EXPECT_EQ(access_for(reader, AccessGroups{}), PeerAccess::none);  // groups that do not exist
  // The daemon's own user changes like root; other users are not affected by it.
  AccessGroups own = g;
  own.daemon_uid = 1002;
  EXPECT_EQ(access_for(nobody, own), PeerAccess::change);
  EXPECT_EQ(access_for(reader, own), PeerAccess::read);
}

}  // namespace
