// SPDX-License-Identifier: Apache-2.0
// The daemon's side of the socket protocol (the pure part is tested in tests/protocol):
// calibration documents become calibrations the pipeline can apply (from_stored), and peer
// credentials give the access the methods need (peer_auth.hpp, docs/protocol.md).
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>

#include "plumb/daemon/peer_auth.hpp"
#include "plumb/daemon/pipeline.hpp"
#include "plumb/protocol/protocol.hpp"

namespace {

using namespace plumb::daemon;
using namespace plumb::protocol;
using json = nlohmann::json;

// The shape of `plumbctl calib solve --json` (cli/calib/solve_report.cpp's report_json).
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
  const json one = {
      {"model", "additive"},
      {"parameters", json::array({{{"name", "pitch_correction_deg"}, {"value", 0.1}},
                                  {{"name", "roll_correction_deg"}, {"value", -0.2}}})}};
  auto c = calibration_from_document(one.dump(), "L1", "");
  ASSERT_TRUE(c);
  EXPECT_TRUE(from_stored(*c));
  const json obj = {{"model", "additive"},
                    {"parameters", {{"pitch_correction_deg", 0.1}, {"roll_correction_deg", -0.2}}}};
  EXPECT_TRUE(calibration_from_document(obj.dump(), "L1", ""));
  json exported = {{"format", "plumb-calibrations"}, {"calibrations", json::array({one, one})}};
  exported["calibrations"][0]["sensor"] = "L1";
  exported["calibrations"][1]["sensor"] = "L2";
  EXPECT_TRUE(calibration_from_document(exported.dump(), "L1", ""));
  EXPECT_FALSE(calibration_from_document(exported.dump(), "L3", ""));
  EXPECT_FALSE(
      calibration_from_document(R"({"model":"additive","parameters":{"p":"x"}})", "L1", ""));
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
