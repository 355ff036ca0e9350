// SPDX-License-Identifier: Apache-2.0
// Unit tests of the socket protocol's pure functions, as both ends share them: request
// parsing, validation, error codes, reply framing, the calibration document's parameter
// names (plumb/protocol/protocol.hpp, docs/protocol.md).
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>

#include "plumb/protocol/protocol.hpp"

namespace {

using namespace plumb::protocol;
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
  EXPECT_EQ(code_of(R"({"method":"history","params":{"sensor":"a b"}})"),
            ErrorCode::invalid_params);
  EXPECT_EQ(code_of(R"({"method":"history","params":{"sensor":"s","points":0}})"),
            ErrorCode::invalid_params);
  EXPECT_EQ(code_of(R"({"method":"history","params":{"sensor":"s","points":1.5}})"),
            ErrorCode::invalid_params);
  EXPECT_EQ(
      code_of(R"({"method":"history","params":{"sensor":"s","from_utc_ns":5,"to_utc_ns":5}})"),
      ErrorCode::invalid_params);
  EXPECT_EQ(code_of(R"({"method":"history","params":{"sensor":"s","values":"cooked"}})"),
            ErrorCode::invalid_params);
  EXPECT_EQ(code_of(R"({"method":"events","params":{"kinds":["nope"]}})"),
            ErrorCode::invalid_params);
  {
    auto ev = parse_request(R"({"method":"events","params":{"kinds":["access_denied"]}})", kNow);
    ASSERT_TRUE(ev) << ev.error().message;
    EXPECT_EQ(ev->kinds, std::vector<std::string>{"access_denied"});
  }
  EXPECT_EQ(code_of(R"({"method":"calib.apply","params":{"sensor":"s"}})"),
            ErrorCode::invalid_params);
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

// plumbctl builds its request lines with request_line: what plumbd parses back is the method
// and the parameters sent, with the version plumbd speaks.
TEST(SocketProtocol, RequestLineRoundTrip) {
  const std::string line =
      request_line("1", Method::calib_rollback, R"({"sensor":"L1","to":"none"})");
  const auto j = json::parse(line);
  EXPECT_EQ(j["v"], kProtocolVersion);
  EXPECT_EQ(j["method"], "calib.rollback");
  auto r = parse_request(line, kNow);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->method, Method::calib_rollback);
  EXPECT_EQ(r->id_json, "1");
  EXPECT_EQ(r->sensor, "L1");
  EXPECT_EQ(r->rollback_to, 0);
}

// Every code's number is the one docs/protocol.md lists, and reads back from the number.
TEST(SocketProtocol, ErrorCodeNumbersReadBack) {
  for (int n = 1; n <= 17; ++n) {
    const auto c = error_code_from_int(n);
    ASSERT_TRUE(c) << n;
    EXPECT_EQ(static_cast<int>(*c), n);
    EXPECT_STRNE(to_string(*c), "unknown") << n;
  }
  EXPECT_FALSE(error_code_from_int(0));
  EXPECT_FALSE(error_code_from_int(18));
  EXPECT_EQ(error_code_from_int(14), ErrorCode::busy);
  EXPECT_STREQ(to_string(ErrorCode::storage_timeout), "storage_timeout");
}

// A calib solve document becomes the stored parameters the daemon's pipeline reads by the
// same names (calibration_document.hpp).
TEST(SocketProtocol, CalibrationDocumentParameterNames) {
  const json solve = {{"additive",
                       {{"pitch", {{"mean_deg", 0.0978}, {"se_deg", 0.01}}},
                        {"roll", {{"mean_deg", -0.2199}, {"se_deg", 0.02}}}}},
                      {"mounting",
                       {{"yaw_estimable", true},
                        {"yaw_deg", 1.5},
                        {"yaw_se_deg", 0.3},
                        {"offset_x_deg", -0.09},
                        {"offset_y_deg", -0.21},
                        {"offset_pitch_se_deg", 0.01},
                        {"offset_roll_se_deg", 0.02}}},
                      {"recommended", "mounting"}};
  auto m = calibration_from_document(solve.dump(), "L1", "");
  ASSERT_TRUE(m) << m.error().message;
  EXPECT_EQ(m->model, kModelMounting);
  ASSERT_EQ(m->parameters.size(), 3u);
  EXPECT_EQ(m->parameters[0].name, kParamYawDeg);
  EXPECT_DOUBLE_EQ(m->parameters[0].value, 1.5);
  EXPECT_DOUBLE_EQ(m->parameters[0].std_error, 0.3);
  EXPECT_EQ(m->parameters[1].name, kParamOffsetXDeg);
  EXPECT_DOUBLE_EQ(m->parameters[1].value, -0.09);
  EXPECT_EQ(m->parameters[2].name, kParamOffsetYDeg);
  EXPECT_DOUBLE_EQ(m->parameters[2].std_error, 0.02);
  auto a = calibration_from_document(solve.dump(), "L1", "additive");
  ASSERT_TRUE(a) << a.error().message;
  EXPECT_EQ(a->model, kModelAdditive);
  ASSERT_EQ(a->parameters.size(), 2u);
  EXPECT_EQ(a->parameters[0].name, kParamPitchCorrectionDeg);
  EXPECT_DOUBLE_EQ(a->parameters[0].value, 0.0978);
  EXPECT_EQ(a->parameters[1].name, kParamRollCorrectionDeg);
  EXPECT_DOUBLE_EQ(a->parameters[1].std_error, 0.02);
}

}  // namespace
